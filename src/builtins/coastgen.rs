//! The coast-field generator behind `src/bin/coastgen.rs`: decodes the Natural Earth land
//! polygons (TopoJSON: quantized, delta-encoded arcs), selects continents (and islands above a
//! threshold on request), computes the exact signed great-circle distance to their coast on a
//! global grid, and writes the field file and the coastline polylines.
//!
//! Geometry: the sphere R = 6371.0088 km; lat/lon taken as spherical coordinates. Distance: exact
//! great-circle distance to the coast segments (great-circle arcs between consecutive vertices),
//! found through a bounding-volume hierarchy over the arcs; artificial edges (polygon cuts along
//! ±180° and Antarctica's closing ring at −89.999°) are not coast and are dropped. Sign: even-odd
//! point-in-polygon on the rings with longitudes unwrapped (world-atlas stitches rings across the
//! antimeridian; a ring that winds once around the pole is closed through that pole).
//!
//! This module computes; it reads and writes nothing itself (the binary does the IO).

use serde::Deserialize;

use super::coast::{encode_field, CoastFieldHeader};

/// Mean Earth radius used for every distance here [m].
pub const EARTH_RADIUS_M: f64 = 6_371_008.8;
/// Polygons at least this large are continents: Afro-Eurasia, the Americas, Antarctica,
/// Australia (Greenland, 2.1e6 km², is not).
pub const CONTINENT_MIN_AREA_KM2: f64 = 7.0e6;

/// Why a source file could not be used.
#[derive(Debug, thiserror::Error)]
pub enum CoastGenError {
    #[error("coastgen: source is not valid TopoJSON: {0}")]
    Json(#[from] serde_json::Error),
    #[error("coastgen: source has no `land` object")]
    NoLand,
    #[error("coastgen: arc index {0} out of range")]
    BadArc(i64),
    #[error("coastgen: unsupported geometry type `{0}`")]
    UnsupportedGeometry(String),
    #[error("coastgen: bad grid {n_lat} x {n_lon} (need n_lat >= 5, even n_lon >= 8)")]
    BadGrid { n_lat: usize, n_lon: usize },
    #[error("coastgen: distance {distance_m:.0} m does not fit i16 units of {unit_m} m")]
    OutOfRange { distance_m: f64, unit_m: f64 },
}

#[derive(Deserialize)]
struct Topology {
    objects: std::collections::HashMap<String, GeometryObject>,
    arcs: Vec<Vec<[i64; 2]>>,
    transform: Transform,
}

#[derive(Deserialize)]
struct Transform {
    scale: [f64; 2],
    translate: [f64; 2],
}

#[derive(Deserialize)]
struct GeometryObject {
    #[serde(rename = "type")]
    kind: String,
    #[serde(default)]
    geometries: Vec<GeometryObject>,
    #[serde(default)]
    arcs: serde_json::Value,
}

/// One land polygon: its rings (first the outer ring, then holes) as (lon, lat) in degrees,
/// closed (last vertex = first), and its area.
#[derive(Clone, Debug)]
pub struct LandPolygon {
    pub rings: Vec<Vec<(f64, f64)>>,
    pub area_km2: f64,
}

/// Whether a polygon counts as continent or island.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum CoastKind {
    Continent,
    Island,
}

/// Which polygons are coast.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct SelectionConfig {
    /// Polygons at least this large [km²] are continents.
    pub continent_min_area_km2: f64,
    /// Islands at least this large [km²] are coast too; `None` for continents only.
    pub island_min_area_km2: Option<f64>,
}

impl Default for SelectionConfig {
    fn default() -> Self {
        SelectionConfig {
            continent_min_area_km2: CONTINENT_MIN_AREA_KM2,
            island_min_area_km2: None,
        }
    }
}

/// Decodes the `land` object of a world-atlas TopoJSON file into polygons.
pub fn decode_topojson(text: &str) -> Result<Vec<LandPolygon>, CoastGenError> {
    let topology: Topology = serde_json::from_str(text)?;
    let land = topology.objects.get("land").ok_or(CoastGenError::NoLand)?;
    // Arcs: quantized positions, delta-encoded from the first.
    let arcs: Vec<Vec<(f64, f64)>> = topology
        .arcs
        .iter()
        .map(|arc| {
            let (mut x, mut y) = (0i64, 0i64);
            arc.iter()
                .map(|[dx, dy]| {
                    x += dx;
                    y += dy;
                    (
                        x as f64 * topology.transform.scale[0] + topology.transform.translate[0],
                        y as f64 * topology.transform.scale[1] + topology.transform.translate[1],
                    )
                })
                .collect()
        })
        .collect();
    let mut polygons = Vec::new();
    collect_polygons(land, &arcs, &mut polygons)?;
    Ok(polygons)
}

fn collect_polygons(
    object: &GeometryObject,
    arcs: &[Vec<(f64, f64)>],
    polygons: &mut Vec<LandPolygon>,
) -> Result<(), CoastGenError> {
    let ring_lists: Vec<serde_json::Value> = match object.kind.as_str() {
        "GeometryCollection" => {
            for geometry in &object.geometries {
                collect_polygons(geometry, arcs, polygons)?;
            }
            return Ok(());
        }
        "Polygon" => vec![object.arcs.clone()],
        "MultiPolygon" => object.arcs.as_array().cloned().unwrap_or_default(),
        other => return Err(CoastGenError::UnsupportedGeometry(other.to_string())),
    };
    for ring_list in ring_lists {
        let mut rings = Vec::new();
        for ring_arcs in ring_list.as_array().cloned().unwrap_or_default() {
            let mut ring: Vec<(f64, f64)> = Vec::new();
            for index in ring_arcs.as_array().cloned().unwrap_or_default() {
                let index = index.as_i64().ok_or(CoastGenError::BadArc(i64::MIN))?;
                // A negative index ~i means arc i reversed.
                let arc_index = (if index >= 0 { index } else { !index }) as usize;
                let arc = arcs.get(arc_index).ok_or(CoastGenError::BadArc(index))?;
                let points: Vec<(f64, f64)> = if index >= 0 {
                    arc.clone()
                } else {
                    arc.iter().rev().copied().collect()
                };
                // Consecutive arcs share their joining vertex.
                let skip = usize::from(!ring.is_empty());
                ring.extend(points.into_iter().skip(skip));
            }
            if ring.len() >= 4 {
                rings.push(ring);
            }
        }
        if !rings.is_empty() {
            let area_km2 = polygon_area_km2(&rings);
            polygons.push(LandPolygon { rings, area_km2 });
        }
    }
    Ok(())
}

/// True for Antarctica's artificial closing ring (every vertex at the −89.999° edge).
fn is_pole_artifact(ring: &[(f64, f64)]) -> bool {
    ring.iter().all(|&(_, lat)| lat.abs() > 89.99)
}

/// Ring with longitudes unwrapped (each step the short way round), and its net winding in
/// longitude: 0 for an ordinary ring, ±360 for a ring around a pole.
fn unwrap_ring(ring: &[(f64, f64)]) -> (Vec<(f64, f64)>, f64) {
    let mut unwrapped = Vec::with_capacity(ring.len());
    let mut offset = 0.0;
    let mut previous = ring[0].0;
    for &(lon, lat) in ring {
        let step = lon - previous;
        if step > 180.0 {
            offset -= 360.0;
        } else if step < -180.0 {
            offset += 360.0;
        }
        previous = lon;
        unwrapped.push((lon + offset, lat));
    }
    let winding = unwrapped[unwrapped.len() - 1].0 - unwrapped[0].0;
    (unwrapped, winding)
}

/// The closed planar (lon, lat) polygon used for point-in-polygon: the unwrapped ring, and for a
/// ring around a pole, closed along that pole (the one on the ring's side of the equator).
fn planar_ring(ring: &[(f64, f64)]) -> Vec<(f64, f64)> {
    let (mut planar, winding) = unwrap_ring(ring);
    if winding.abs() > 180.0 {
        let mean_lat = ring.iter().map(|p| p.1).sum::<f64>() / ring.len() as f64;
        let pole = if mean_lat < 0.0 { -90.0 } else { 90.0 };
        let (first, last) = (planar[0], planar[planar.len() - 1]);
        planar.push((last.0, pole));
        planar.push((first.0, pole));
        planar.push(first);
    }
    planar
}

/// Area on the sphere [km²] of the region the rings bound (outer minus holes), from the
/// equal-area cylindrical formula A = R² |Σ Δλ (sin φ1 + sin φ2)/2| on the planar rings.
fn polygon_area_km2(rings: &[Vec<(f64, f64)>]) -> f64 {
    let r_km = EARTH_RADIUS_M / 1000.0;
    let mut total = 0.0;
    for (index, ring) in rings.iter().enumerate() {
        if is_pole_artifact(ring) {
            continue;
        }
        let planar = planar_ring(ring);
        let mut sum = 0.0;
        for pair in planar.windows(2) {
            let (lon1, lat1) = pair[0];
            let (lon2, lat2) = pair[1];
            sum += (lon2 - lon1).to_radians() * (lat1.to_radians().sin() + lat2.to_radians().sin())
                / 2.0;
        }
        let area = sum.abs() * r_km * r_km;
        total += if index == 0 { area } else { -area };
    }
    total
}

/// The coast the field measures distance to: selected polygons, as planar rings for the sign and
/// as great-circle arcs for the distance.
pub struct Coastline {
    /// Planar (unwrapped, closed) rings of the selected polygons, for point-in-polygon.
    planar_rings: Vec<Vec<(f64, f64)>>,
    /// Coast arcs as unit-vector endpoint pairs.
    arcs: Vec<[[f64; 3]; 2]>,
    bvh: Vec<BvhNode>,
    /// Arc indices in BVH leaf order.
    arc_order: Vec<usize>,
    /// Coast polylines of every polygon, selected or not, for drawing.
    pub polylines: Vec<CoastPolyline>,
}

/// One drawable piece of coast: (lon, lat) [deg] vertices, and its polygon's kind and area.
#[derive(Clone, Debug)]
pub struct CoastPolyline {
    pub kind: CoastKind,
    pub area_km2: f64,
    pub points: Vec<(f64, f64)>,
}

fn unit_vector(lon_deg: f64, lat_deg: f64) -> [f64; 3] {
    let (lon, lat) = (lon_deg.to_radians(), lat_deg.to_radians());
    [lat.cos() * lon.cos(), lat.cos() * lon.sin(), lat.sin()]
}

fn dot(a: &[f64; 3], b: &[f64; 3]) -> f64 {
    a[0] * b[0] + a[1] * b[1] + a[2] * b[2]
}

fn cross(a: &[f64; 3], b: &[f64; 3]) -> [f64; 3] {
    [
        a[1] * b[2] - a[2] * b[1],
        a[2] * b[0] - a[0] * b[2],
        a[0] * b[1] - a[1] * b[0],
    ]
}

fn norm(a: &[f64; 3]) -> f64 {
    dot(a, a).sqrt()
}

/// Angle between two unit vectors, accurate at all separations.
fn angle_between(a: &[f64; 3], b: &[f64; 3]) -> f64 {
    norm(&cross(a, b)).atan2(dot(a, b))
}

/// Exact angular distance [rad] from unit vector p to the great-circle arc a→b (shorter arc).
pub fn arc_distance(p: &[f64; 3], a: &[f64; 3], b: &[f64; 3]) -> f64 {
    let normal = cross(a, b);
    let normal_length = norm(&normal);
    if normal_length > 1e-15 {
        // The foot of the perpendicular lies within the arc iff p is on the inner side of both
        // end meridians (the planes through the normal and each endpoint).
        let inside_start = dot(&cross(a, p), &normal) >= 0.0;
        let inside_end = dot(&cross(p, b), &normal) >= 0.0;
        if inside_start && inside_end {
            let sine = (dot(p, &normal) / normal_length).abs().min(1.0);
            return sine.asin();
        }
    }
    angle_between(p, a).min(angle_between(p, b))
}

#[derive(Clone, Copy, Debug)]
struct BvhNode {
    lower: [f64; 3],
    upper: [f64; 3],
    /// Leaf: arcs arc_order[first..first + count]; inner: children `first` and `first + 1`.
    first: usize,
    count: usize,
}

const LEAF_SIZE: usize = 4;

/// Axis-aligned box of an arc, grown by the arc's bulge beyond its chord.
fn arc_box(arc: &[[f64; 3]; 2]) -> ([f64; 3], [f64; 3]) {
    let [a, b] = arc;
    let half_angle = 0.5 * angle_between(a, b);
    let margin = 1.0 / half_angle.cos() - 1.0 + 1e-12;
    let lower = std::array::from_fn(|i| a[i].min(b[i]) - margin);
    let upper = std::array::from_fn(|i| a[i].max(b[i]) + margin);
    (lower, upper)
}

/// Squared Euclidean distance from p to a box.
fn box_distance_squared(p: &[f64; 3], lower: &[f64; 3], upper: &[f64; 3]) -> f64 {
    let mut sum = 0.0;
    for i in 0..3 {
        let gap = (lower[i] - p[i]).max(p[i] - upper[i]).max(0.0);
        sum += gap * gap;
    }
    sum
}

impl Coastline {
    /// Selects the coast from decoded polygons.
    pub fn new(polygons: &[LandPolygon], selection: &SelectionConfig) -> Coastline {
        let mut planar_rings = Vec::new();
        let mut arcs = Vec::new();
        let mut polylines = Vec::new();
        for polygon in polygons {
            let kind = if polygon.area_km2 >= selection.continent_min_area_km2 {
                CoastKind::Continent
            } else {
                CoastKind::Island
            };
            let selected = kind == CoastKind::Continent
                || selection
                    .island_min_area_km2
                    .is_some_and(|min| polygon.area_km2 >= min);
            for ring in &polygon.rings {
                if is_pole_artifact(ring) {
                    continue;
                }
                // Polylines for drawing: every polygon, split where an artificial edge is dropped.
                let mut line: Vec<(f64, f64)> = vec![ring[0]];
                for pair in ring.windows(2) {
                    let (start, end) = (pair[0], pair[1]);
                    let artificial = start.0.abs() == 180.0 && start.0 == end.0;
                    if artificial {
                        if line.len() >= 2 {
                            polylines.push(CoastPolyline {
                                kind,
                                area_km2: polygon.area_km2,
                                points: std::mem::take(&mut line),
                            });
                        }
                        line = vec![end];
                        continue;
                    }
                    line.push(end);
                    if selected {
                        arcs.push([unit_vector(start.0, start.1), unit_vector(end.0, end.1)]);
                    }
                }
                if line.len() >= 2 {
                    polylines.push(CoastPolyline {
                        kind,
                        area_km2: polygon.area_km2,
                        points: line,
                    });
                }
                if selected {
                    planar_rings.push(planar_ring(ring));
                }
            }
        }
        let mut coastline = Coastline {
            planar_rings,
            arcs,
            bvh: Vec::new(),
            arc_order: Vec::new(),
            polylines,
        };
        coastline.build_bvh();
        coastline
    }

    /// Number of coast arcs the distance is measured to.
    pub fn n_arcs(&self) -> usize {
        self.arcs.len()
    }

    fn build_bvh(&mut self) {
        let boxes: Vec<([f64; 3], [f64; 3])> = self.arcs.iter().map(arc_box).collect();
        let mut order: Vec<usize> = (0..self.arcs.len()).collect();
        let mut nodes = vec![BvhNode {
            lower: [0.0; 3],
            upper: [0.0; 3],
            first: 0,
            count: 0,
        }];
        // Work list of (node index, range in `order`).
        let mut pending = vec![(0usize, 0usize, order.len())];
        while let Some((node, start, end)) = pending.pop() {
            let mut lower = [f64::INFINITY; 3];
            let mut upper = [f64::NEG_INFINITY; 3];
            for &arc in &order[start..end] {
                for i in 0..3 {
                    lower[i] = lower[i].min(boxes[arc].0[i]);
                    upper[i] = upper[i].max(boxes[arc].1[i]);
                }
            }
            nodes[node].lower = lower;
            nodes[node].upper = upper;
            if end - start <= LEAF_SIZE {
                nodes[node].first = start;
                nodes[node].count = end - start;
                continue;
            }
            let axis = (0..3)
                .max_by(|&i, &j| (upper[i] - lower[i]).total_cmp(&(upper[j] - lower[j])))
                .unwrap_or(0);
            let middle = start + (end - start) / 2;
            let centre = |arc: usize| boxes[arc].0[axis] + boxes[arc].1[axis];
            order[start..end]
                .select_nth_unstable_by(middle - start, |&a, &b| centre(a).total_cmp(&centre(b)));
            let left = nodes.len();
            nodes.push(BvhNode {
                lower: [0.0; 3],
                upper: [0.0; 3],
                first: 0,
                count: 0,
            });
            nodes.push(BvhNode {
                lower: [0.0; 3],
                upper: [0.0; 3],
                first: 0,
                count: 0,
            });
            nodes[node].first = left;
            nodes[node].count = 0;
            pending.push((left, start, middle));
            pending.push((left + 1, middle, end));
        }
        self.bvh = nodes;
        self.arc_order = order;
    }

    /// Angular distance [rad] from p to the nearest coast arc, given an upper bound (the search
    /// prunes everything farther; pass π when none is known). Returns π for an empty coast.
    pub fn nearest_angle(&self, p: &[f64; 3], upper_bound: f64) -> f64 {
        let mut best = upper_bound.min(std::f64::consts::PI);
        if self.arcs.is_empty() {
            return best;
        }
        let chord = |angle: f64| {
            let half_chord = (0.5 * angle).sin();
            4.0 * half_chord * half_chord
        };
        let mut best_chord_squared = chord(best);
        let mut stack = vec![0usize];
        while let Some(node_index) = stack.pop() {
            let node = self.bvh[node_index];
            if box_distance_squared(p, &node.lower, &node.upper) > best_chord_squared {
                continue;
            }
            if node.count > 0 {
                for &arc in &self.arc_order[node.first..node.first + node.count] {
                    let [a, b] = &self.arcs[arc];
                    let angle = arc_distance(p, a, b);
                    if angle < best {
                        best = angle;
                        best_chord_squared = chord(best);
                    }
                }
            } else {
                // Visit the nearer child first (pushed last).
                let (left, right) = (node.first, node.first + 1);
                let distance_left =
                    box_distance_squared(p, &self.bvh[left].lower, &self.bvh[left].upper);
                let distance_right =
                    box_distance_squared(p, &self.bvh[right].lower, &self.bvh[right].upper);
                if distance_left < distance_right {
                    stack.push(right);
                    stack.push(left);
                } else {
                    stack.push(left);
                    stack.push(right);
                }
            }
        }
        best
    }

    /// Brute-force nearest angle over every arc (for checking the hierarchy).
    pub fn nearest_angle_brute_force(&self, p: &[f64; 3]) -> f64 {
        self.arcs
            .iter()
            .map(|[a, b]| arc_distance(p, a, b))
            .fold(std::f64::consts::PI, f64::min)
    }

    /// Sorted crossing longitudes [deg] of the planar rings with the parallel `lat_deg`, each
    /// also shifted by ±360° so that a query longitude in [−180°, 180°] sees unwrapped rings.
    fn crossings(&self, lat_deg: f64) -> Vec<f64> {
        // Points exactly on a pole row or the ±89.999° closure are tested just inside it.
        let lat = lat_deg.clamp(-89.99, 89.99);
        let mut crossings = Vec::new();
        for ring in &self.planar_rings {
            for pair in ring.windows(2) {
                let ((x1, y1), (x2, y2)) = (pair[0], pair[1]);
                // Half-open rule: each vertex belongs to the edge above it.
                if (y1 <= lat) != (y2 <= lat) {
                    let x = x1 + (lat - y1) / (y2 - y1) * (x2 - x1);
                    crossings.extend([x - 360.0, x, x + 360.0]);
                }
            }
        }
        crossings.sort_by(f64::total_cmp);
        crossings
    }

    /// True when (lon, lat) [deg] lies inside a selected polygon, given the parallel's crossings.
    fn inside_with(crossings: &[f64], lon_deg: f64) -> bool {
        // Longitude −180° exactly is tested just east of it, inside polygons cut there.
        let lon = if lon_deg <= -180.0 {
            -180.0 + 1e-9
        } else {
            lon_deg
        };
        crossings.partition_point(|&x| x < lon) % 2 == 1
    }

    /// True when (lon, lat) [deg], lon in [−180°, 180°], lies on selected land.
    pub fn is_inside(&self, lon_deg: f64, lat_deg: f64) -> bool {
        Self::inside_with(&self.crossings(lat_deg), lon_deg)
    }

    /// Exact signed distance [m] (positive at sea) at (lon, lat) [deg], lon in [−180°, 180°].
    pub fn signed_distance_m(&self, lon_deg: f64, lat_deg: f64) -> f64 {
        let angle = self.nearest_angle(&unit_vector(lon_deg, lat_deg), std::f64::consts::PI);
        let sign = if self.is_inside(lon_deg, lat_deg) {
            -1.0
        } else {
            1.0
        };
        sign * angle * EARTH_RADIUS_M
    }

    /// Signed distances [m] on the global grid of the field format (rows −90° to 90°, columns
    /// from −180° eastwards), row-major.
    pub fn grid_samples(&self, n_lat: usize, n_lon: usize) -> Vec<f64> {
        let mut samples = Vec::with_capacity(n_lat * n_lon);
        let lat_step = 180.0 / (n_lat - 1) as f64;
        let lon_step = 360.0 / n_lon as f64;
        for i in 0..n_lat {
            let lat = -90.0 + lat_step * i as f64;
            let crossings = self.crossings(lat);
            // The distance is 1-Lipschitz: the previous node's distance plus the node spacing
            // bounds this one, which prunes the search.
            let spacing = (lon_step.to_radians() * lat.to_radians().cos()).abs() + 1e-9;
            let mut previous = std::f64::consts::PI;
            for j in 0..n_lon {
                let lon = -180.0 + lon_step * j as f64;
                let bound = if j == 0 {
                    std::f64::consts::PI
                } else {
                    previous + spacing
                };
                let angle = self.nearest_angle(&unit_vector(lon, lat), bound);
                previous = angle;
                let sign = if Self::inside_with(&crossings, lon) {
                    -1.0
                } else {
                    1.0
                };
                samples.push(sign * angle * EARTH_RADIUS_M);
            }
        }
        samples
    }
}

/// Grid and encoding of a generated field.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct GridConfig {
    /// Rows from −90° to 90° inclusive (721 for 0.25°).
    pub n_lat: usize,
    /// Columns from −180° eastwards (1440 for 0.25°), even.
    pub n_lon: usize,
    /// Metres per stored i16 unit (200 m covers ±6553 km; the farthest point from a continent,
    /// in the central Pacific, is about 6100 km away).
    pub unit_m: f64,
}

/// Computes and encodes the field file for a coastline.
pub fn generate_field(
    coastline: &Coastline,
    selection: &SelectionConfig,
    grid: &GridConfig,
) -> Result<Vec<u8>, CoastGenError> {
    if grid.n_lat < 5 || grid.n_lon < 8 || !grid.n_lon.is_multiple_of(2) {
        return Err(CoastGenError::BadGrid {
            n_lat: grid.n_lat,
            n_lon: grid.n_lon,
        });
    }
    let samples = coastline.grid_samples(grid.n_lat, grid.n_lon);
    let limit = i16::MAX as f64 * grid.unit_m;
    if let Some(&distance_m) = samples.iter().find(|d| d.abs() > limit) {
        return Err(CoastGenError::OutOfRange {
            distance_m,
            unit_m: grid.unit_m,
        });
    }
    let header = CoastFieldHeader {
        n_lat: grid.n_lat,
        n_lon: grid.n_lon,
        unit_m: grid.unit_m,
        continent_min_area_km2: selection.continent_min_area_km2,
        island_min_area_km2: selection.island_min_area_km2.unwrap_or(f64::INFINITY),
    };
    Ok(encode_field(&header, &samples))
}

/// The coastline polylines as JSON: `{"source", "units", "lines": [{"kind", "area_km2",
/// "points": [[lon, lat], ...]}]}`, degrees rounded to 0.001°. Lines may cross the
/// antimeridian (a step of more than 180° in longitude): a plotter splits them there.
pub fn polylines_json(coastline: &Coastline, source_name: &str) -> String {
    let mut out = String::new();
    out.push_str("{\"source\":");
    out.push_str(&serde_json::Value::String(source_name.to_string()).to_string());
    out.push_str(",\"units\":\"degrees (lon, lat)\",\"lines\":[\n");
    for (index, polyline) in coastline.polylines.iter().enumerate() {
        let (kind, area, points) = (polyline.kind, polyline.area_km2, &polyline.points);
        if index > 0 {
            out.push_str(",\n");
        }
        let kind = match kind {
            CoastKind::Continent => "continent",
            CoastKind::Island => "island",
        };
        out.push_str(&format!(
            "{{\"kind\":\"{kind}\",\"area_km2\":{area:.0},\"points\":["
        ));
        for (k, (lon, lat)) in points.iter().enumerate() {
            if k > 0 {
                out.push(',');
            }
            out.push_str(&format!("[{},{}]", round3(*lon), round3(*lat)));
        }
        out.push_str("]}");
    }
    out.push_str("\n]}\n");
    out
}

fn round3(value: f64) -> f64 {
    (value * 1000.0).round() / 1000.0
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn arc_distance_matches_closed_forms() {
        // Arc along the equator from lon 0 to lon 10°: a point at lat 3°, lon 5° is 3° away;
        // a point at lon 15° on the equator is 5° from the end.
        let a = unit_vector(0.0, 0.0);
        let b = unit_vector(10.0, 0.0);
        let d = arc_distance(&unit_vector(5.0, 3.0), &a, &b);
        assert!((d - 3f64.to_radians()).abs() < 1e-13);
        let d = arc_distance(&unit_vector(15.0, 0.0), &a, &b);
        assert!((d - 5f64.to_radians()).abs() < 1e-13);
        // Meridian arc from (20°, 0) to (20°, 40°); the point (25°, 20°): distance to the
        // meridian is asin(cos 20° sin 5°).
        let d = arc_distance(
            &unit_vector(25.0, 20.0),
            &unit_vector(20.0, 0.0),
            &unit_vector(20.0, 40.0),
        );
        let expected = (20f64.to_radians().cos() * 5f64.to_radians().sin()).asin();
        assert!((d - expected).abs() < 1e-13);
    }

    /// A synthetic square "continent" from lon −10..10, lat −10..10, as a TopoJSON file.
    fn square_topojson() -> String {
        // Quantization: scale 0.5°, translate (−180, −90); arcs delta-encoded.
        let corners = [(340, 160), (380, 160), (380, 200), (340, 200), (340, 160)];
        let mut deltas = vec![[corners[0].0, corners[0].1]];
        for pair in corners.windows(2) {
            deltas.push([pair[1].0 - pair[0].0, pair[1].1 - pair[0].1]);
        }
        format!(
            "{{\"type\":\"Topology\",\"objects\":{{\"land\":{{\"type\":\"GeometryCollection\",\
             \"geometries\":[{{\"type\":\"MultiPolygon\",\"arcs\":[[[0]]]}}]}}}},\
             \"arcs\":[{}],\"transform\":{{\"scale\":[0.5,0.5],\"translate\":[-180,-90]}}}}",
            serde_json::to_string(&deltas).unwrap_or_default()
        )
    }

    #[test]
    fn decodes_a_synthetic_square_and_measures_signed_distance() {
        let polygons = decode_topojson(&square_topojson()).expect("valid TopoJSON");
        assert_eq!(polygons.len(), 1);
        assert_eq!(polygons[0].rings[0][1], (10.0, -10.0));
        // Area of the lat-lon square: R² Δλ (sin 10° − sin −10°).
        let r_km = EARTH_RADIUS_M / 1000.0;
        let expected_area = r_km * r_km * 20f64.to_radians() * 2.0 * 10f64.to_radians().sin();
        assert!((polygons[0].area_km2 - expected_area).abs() < 1e-6 * expected_area);
        let selection = SelectionConfig {
            continent_min_area_km2: 1.0e6,
            island_min_area_km2: None,
        };
        let coastline = Coastline::new(&polygons, &selection);
        assert_eq!(coastline.n_arcs(), 4);
        // Centre: 10° from the west/east meridian edges (closer than the parallels' arcs).
        let centre = coastline.signed_distance_m(0.0, 0.0);
        assert!(
            (centre + 10f64.to_radians() * EARTH_RADIUS_M).abs() < 1e-6,
            "{centre}"
        );
        // At sea on the equator 5° east of the square: 5° from the east edge.
        let east = coastline.signed_distance_m(15.0, 0.0);
        assert!(
            (east - 5f64.to_radians() * EARTH_RADIUS_M).abs() < 1e-6,
            "{east}"
        );
        // Across the antimeridian, (−170°, 0) lies on the great circle of the west edge's
        // meridian, behind the pole: nearest are the corners (±10°, −10°)... by the cosine rule
        // cos d = cos 160° cos 10°.
        let far = coastline.signed_distance_m(-170.0, 0.0);
        let expected =
            (160f64.to_radians().cos() * 10f64.to_radians().cos()).acos() * EARTH_RADIUS_M;
        assert!((far - expected).abs() < 1e-6, "{far} vs {expected}");
        assert!(coastline.is_inside(-9.99, 9.99) && !coastline.is_inside(10.01, 0.0));
    }

    #[test]
    fn hierarchy_agrees_with_brute_force() {
        let polygons = decode_topojson(&square_topojson()).expect("valid TopoJSON");
        let coastline = Coastline::new(
            &polygons,
            &SelectionConfig {
                continent_min_area_km2: 1.0,
                island_min_area_km2: None,
            },
        );
        for k in 0..200 {
            let lon = -180.0 + (k as f64 * 37.1) % 360.0;
            let lat = -89.0 + (k as f64 * 13.7) % 178.0;
            let p = unit_vector(lon, lat);
            let fast = coastline.nearest_angle(&p, std::f64::consts::PI);
            let slow = coastline.nearest_angle_brute_force(&p);
            assert!((fast - slow).abs() < 1e-14, "({lon}, {lat})");
        }
    }

    #[test]
    fn unwrapping_closes_a_ring_around_the_south_pole() {
        // A ring at −60° all the way round, crossing the antimeridian once.
        let ring: Vec<(f64, f64)> = (0..=36)
            .map(|k| (-180.0 + 10.0 * k as f64, -60.0))
            .collect();
        let ring: Vec<(f64, f64)> = ring
            .into_iter()
            .map(|(lon, lat)| (if lon >= 180.0 { -180.0 } else { lon }, lat))
            .collect();
        let (_, winding) = unwrap_ring(&ring);
        assert!((winding.abs() - 360.0).abs() < 1e-9);
        let area = polygon_area_km2(&[ring]);
        let r_km = EARTH_RADIUS_M / 1000.0;
        let cap = 2.0 * std::f64::consts::PI * r_km * r_km * (1.0 - 60f64.to_radians().sin());
        assert!((area - cap).abs() < 1e-6 * cap, "{area} vs {cap}");
    }
}
