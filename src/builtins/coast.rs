//! The signed distance to the continental coast, `coast_distance(lat, lon)` [m], positive at sea,
//! evaluated from a precomputed global lon/lat grid (`stdlib/data/coast_field.bin`, written by
//! `coastgen`) with an interpolating cubic B-spline: C2, with exact first and second derivatives
//! in (lat, lon) [rad].
//!
//! The grid covers the whole sphere: rows from the south pole to the north pole, columns from
//! −180° eastwards, longitude periodic. Across a pole the field continues on the opposite
//! meridian (f(−90° − δ, λ) = f(−90° + δ, λ + 180°)), so each meridian pair forms one periodic
//! loop and the prefilter is periodic in both directions; the interpolant is smooth through the
//! poles and constant in longitude on the pole rows (to the f32 rounding of the coefficients,
//! below 0.5 m). Any longitude is accepted (wrapped); a
//! latitude beyond ±90° is continued through the pole the same way.
//!
//! This file owns the byte format (header + samples) and the evaluation; it does no IO and knows
//! nothing of how the samples were computed (`coastgen`).

use super::spline::periodic_bspline_prefilter;
use super::{check_buffers, Builtin};

const MAGIC: &[u8; 8] = b"OCPCOAST";
const VERSION: u32 = 1;
/// Bytes before the samples: magic, version, n_lat, n_lon, unit, two area thresholds.
pub const HEADER_BYTES: usize = 8 + 4 + 4 + 4 + 8 + 8 + 8;

/// What the field file says about itself.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct CoastFieldHeader {
    /// Rows, from −90° to +90° inclusive, spacing 180°/(n_lat − 1).
    pub n_lat: usize,
    /// Columns, from −180° eastwards, spacing 360°/n_lon (even, so that meridians pair up).
    pub n_lon: usize,
    /// Metres per stored unit (samples are little-endian i16).
    pub unit_m: f64,
    /// Polygons at least this large [km²] are continents.
    pub continent_min_area_km2: f64,
    /// Polygons at least this large [km²] also count as coast (islands); +inf for none.
    pub island_min_area_km2: f64,
}

/// Why field bytes were rejected.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum CoastFieldError {
    #[error("coast field: {0} bytes is shorter than the {HEADER_BYTES}-byte header")]
    TooShort(usize),
    #[error("coast field: bad magic (not a coast field file)")]
    BadMagic,
    #[error("coast field: unsupported version {0} (expected {VERSION})")]
    UnsupportedVersion(u32),
    #[error("coast field: bad grid {n_lat} x {n_lon} (need n_lat >= 5, even n_lon >= 8)")]
    BadGrid { n_lat: usize, n_lon: usize },
    #[error("coast field: unit {0} m is not a positive number")]
    BadUnit(f64),
    #[error("coast field: expected {expected} sample bytes, found {found}")]
    WrongLength { expected: usize, found: usize },
}

/// The field's value and derivatives at one point: metres, per radian.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct CoastSample {
    pub distance_m: f64,
    pub d_lat: f64,
    pub d_lon: f64,
    pub d_lat_lat: f64,
    pub d_lat_lon: f64,
    pub d_lon_lon: f64,
}

/// The interpolating B-spline of the field. The prefilter (tens of ms at 0.25°) runs on the
/// first evaluation, not at loading: every `ocp` command loads the field, most missions never
/// call `coast_distance` (it was 45 % of a Bryson–Denham solve).
#[derive(Clone, Debug)]
pub struct CoastField {
    header: CoastFieldHeader,
    /// The field's samples [m], row-major (south to north, then west to east), until the
    /// spline is built from them.
    samples_m: Vec<f64>,
    spline: std::sync::OnceLock<Spline>,
}

/// The prefiltered coefficients and the grid constants of the evaluation.
#[derive(Clone, Debug)]
struct Spline {
    /// B-spline coefficients [m], padded: rows −1..=n_lat (ghost rows across the poles),
    /// columns −1..=n_lon + 1 (periodic), row-major. Stored as f32 (0.4 m resolution at the
    /// largest distances, far below the i16 sample unit) to halve the memory traffic; the
    /// derivatives are exact for the interpolant of these coefficients.
    coefficients: Vec<f32>,
    padded_cols: usize,
    /// Inverse grid spacings [1/rad] (multiplications in the hot path).
    rows_per_rad: f64,
    cols_per_rad: f64,
}

/// Encodes a field file from samples [m] in row-major order (south to north, then west to
/// east), rounding to the header's unit and saturating at the i16 range.
pub fn encode_field(header: &CoastFieldHeader, samples_m: &[f64]) -> Vec<u8> {
    let mut bytes = Vec::with_capacity(HEADER_BYTES + 2 * samples_m.len());
    bytes.extend_from_slice(MAGIC);
    bytes.extend_from_slice(&VERSION.to_le_bytes());
    bytes.extend_from_slice(&(header.n_lat as u32).to_le_bytes());
    bytes.extend_from_slice(&(header.n_lon as u32).to_le_bytes());
    bytes.extend_from_slice(&header.unit_m.to_le_bytes());
    bytes.extend_from_slice(&header.continent_min_area_km2.to_le_bytes());
    bytes.extend_from_slice(&header.island_min_area_km2.to_le_bytes());
    for sample in samples_m {
        let units = (sample / header.unit_m)
            .round()
            .clamp(i16::MIN as f64, i16::MAX as f64);
        bytes.extend_from_slice(&(units as i16).to_le_bytes());
    }
    bytes
}

fn read_u32(bytes: &[u8], at: usize) -> u32 {
    let mut word = [0u8; 4];
    word.copy_from_slice(&bytes[at..at + 4]);
    u32::from_le_bytes(word)
}

fn read_f64(bytes: &[u8], at: usize) -> f64 {
    let mut word = [0u8; 8];
    word.copy_from_slice(&bytes[at..at + 8]);
    f64::from_le_bytes(word)
}

/// Cubic B-spline weights of the four knots around t ∈ [0, 1], and their first and second
/// derivatives in t.
#[inline]
fn bspline_weights(t: f64) -> ([f64; 4], [f64; 4], [f64; 4]) {
    const SIXTH: f64 = 1.0 / 6.0;
    let u = 1.0 - t;
    let t2 = t * t;
    let t3 = t2 * t;
    let w0 = u * u * u * SIXTH;
    let w1 = 2.0 / 3.0 - t2 + 0.5 * t3;
    let w3 = t3 * SIXTH;
    (
        [w0, w1, 1.0 - w0 - w1 - w3, w3],
        [
            -0.5 * u * u,
            1.5 * t2 - 2.0 * t,
            -1.5 * t2 + t + 0.5,
            0.5 * t2,
        ],
        [u, 3.0 * t - 2.0, 1.0 - 3.0 * t, t],
    )
}

/// Parses and validates a field file into its header and raw i16 samples.
pub fn decode_field(bytes: &[u8]) -> Result<(CoastFieldHeader, Vec<i16>), CoastFieldError> {
    if bytes.len() < HEADER_BYTES {
        return Err(CoastFieldError::TooShort(bytes.len()));
    }
    if &bytes[..8] != MAGIC {
        return Err(CoastFieldError::BadMagic);
    }
    let version = read_u32(bytes, 8);
    if version != VERSION {
        return Err(CoastFieldError::UnsupportedVersion(version));
    }
    let n_lat = read_u32(bytes, 12) as usize;
    let n_lon = read_u32(bytes, 16) as usize;
    let header = CoastFieldHeader {
        n_lat,
        n_lon,
        unit_m: read_f64(bytes, 20),
        continent_min_area_km2: read_f64(bytes, 28),
        island_min_area_km2: read_f64(bytes, 36),
    };
    if n_lat < 5 || n_lon < 8 || !n_lon.is_multiple_of(2) || n_lat > 1 << 15 || n_lon > 1 << 16 {
        return Err(CoastFieldError::BadGrid { n_lat, n_lon });
    }
    if header.unit_m.is_nan() || header.unit_m <= 0.0 || header.unit_m.is_infinite() {
        return Err(CoastFieldError::BadUnit(header.unit_m));
    }
    let expected = 2 * n_lat * n_lon;
    let found = bytes.len() - HEADER_BYTES;
    if found != expected {
        return Err(CoastFieldError::WrongLength { expected, found });
    }
    let samples = bytes[HEADER_BYTES..]
        .chunks_exact(2)
        .map(|pair| i16::from_le_bytes([pair[0], pair[1]]))
        .collect();
    Ok((header, samples))
}

impl CoastField {
    /// Parses and validates a field file; the B-spline is built on the first evaluation.
    pub fn from_bytes(bytes: &[u8]) -> Result<CoastField, CoastFieldError> {
        let (header, samples) = decode_field(bytes)?;
        let samples_m = samples
            .iter()
            .map(|&units| units as f64 * header.unit_m)
            .collect();
        Ok(Self::from_samples(header, samples_m))
    }

    fn from_samples(header: CoastFieldHeader, samples_m: Vec<f64>) -> CoastField {
        CoastField {
            header,
            samples_m,
            spline: std::sync::OnceLock::new(),
        }
    }

    fn spline(&self) -> &Spline {
        self.spline
            .get_or_init(|| Spline::new(&self.header, self.samples_m.clone()))
    }

    /// The file's header.
    pub fn header(&self) -> &CoastFieldHeader {
        &self.header
    }
}

impl Spline {
    fn new(header: &CoastFieldHeader, mut grid: Vec<f64>) -> Spline {
        let (n_lat, n_lon) = (header.n_lat, header.n_lon);
        let half = n_lon / 2;
        // Meridian loops: column j up from the south pole to the north pole, then column
        // j + n_lon/2 back down; length 2 (n_lat − 1).
        let loop_len = 2 * (n_lat - 1);
        let mut meridian = vec![0.0; loop_len];
        for j in 0..half {
            for (p, value) in meridian.iter_mut().enumerate() {
                *value = if p < n_lat {
                    grid[p * n_lon + j]
                } else {
                    grid[(loop_len - p) * n_lon + j + half]
                };
            }
            periodic_bspline_prefilter(&mut meridian);
            for (p, value) in meridian.iter().enumerate() {
                if p < n_lat {
                    grid[p * n_lon + j] = *value;
                }
                if p + 1 >= n_lat {
                    grid[((loop_len - p) % loop_len) * n_lon + j + half] = *value;
                }
            }
            // The loop position 0 (south pole) also belongs to column j + half.
            grid[j + half] = meridian[0];
        }
        for row in grid.chunks_exact_mut(n_lon) {
            periodic_bspline_prefilter(row);
        }
        // Pad: ghost row −1 is row 1 shifted by half a turn, ghost row n_lat is row n_lat − 2
        // shifted likewise; columns wrap.
        let padded_cols = n_lon + 3;
        let padded_rows = n_lat + 2;
        let mut coefficients = vec![0.0f32; padded_rows * padded_cols];
        for padded_row in 0..padded_rows {
            let (source_row, shift) = match padded_row {
                0 => (1, half),
                r if r == n_lat + 1 => (n_lat - 2, half),
                r => (r - 1, 0),
            };
            for padded_col in 0..padded_cols {
                let col = (padded_col + n_lon - 1 + shift) % n_lon;
                coefficients[padded_row * padded_cols + padded_col] =
                    grid[source_row * n_lon + col] as f32;
            }
        }
        Spline {
            coefficients,
            padded_cols,
            rows_per_rad: (n_lat - 1) as f64 / std::f64::consts::PI,
            cols_per_rad: n_lon as f64 / (2.0 * std::f64::consts::PI),
        }
    }
}

impl CoastField {
    /// Signed distance [m] and its derivatives in (lat, lon) [rad] at geodetic latitude `lat`
    /// and any longitude `lon` [rad]. Non-finite inputs give non-finite outputs; the builtin
    /// wrapper rejects them first.
    pub fn eval(&self, lat: f64, lon: f64) -> CoastSample {
        use std::f64::consts::{FRAC_PI_2, PI, TAU};
        // Latitudes beyond a pole continue on the opposite meridian; the latitude derivative
        // changes sign there.
        const TURNS_PER_RAD: f64 = 1.0 / TAU;
        let mut lat = lat - TAU * ((lat + PI) * TURNS_PER_RAD).floor();
        let mut lon = lon;
        let mut lat_sign = 1.0;
        if lat > FRAC_PI_2 {
            lat = PI - lat;
            lon += PI;
            lat_sign = -1.0;
        } else if lat < -FRAC_PI_2 {
            lat = -PI - lat;
            lon += PI;
            lat_sign = -1.0;
        }
        // Longitude in turns from −180°, wrapped into [0, 1), then in columns.
        let spline = self.spline();
        let turns = (lon + PI) * TURNS_PER_RAD;
        let x = (turns - turns.floor()) * self.header.n_lon as f64;
        let y = (lat + FRAC_PI_2) * spline.rows_per_rad;
        let col = (x.floor() as usize).min(self.header.n_lon - 1);
        let row = (y.floor().max(0.0) as usize).min(self.header.n_lat - 2);
        let (wx, dwx, d2wx) = bspline_weights(x - col as f64);
        let (wy, dwy, d2wy) = bspline_weights(y - row as f64);
        // Padded row `row` is grid row row − 1 (the first of the four), padded col `col` is
        // grid col col − 1.
        let mut value = 0.0;
        let mut d_lon = 0.0;
        let mut d_lon_lon = 0.0;
        let mut d_lat = 0.0;
        let mut d_lat_lon = 0.0;
        let mut d_lat_lat = 0.0;
        for a in 0..4 {
            let start = (row + a) * spline.padded_cols + col;
            let c = &spline.coefficients[start..start + 4];
            let c = [c[0] as f64, c[1] as f64, c[2] as f64, c[3] as f64];
            let r0 = wx[0] * c[0] + wx[1] * c[1] + wx[2] * c[2] + wx[3] * c[3];
            let r1 = dwx[0] * c[0] + dwx[1] * c[1] + dwx[2] * c[2] + dwx[3] * c[3];
            let r2 = d2wx[0] * c[0] + d2wx[1] * c[1] + d2wx[2] * c[2] + d2wx[3] * c[3];
            value += wy[a] * r0;
            d_lon += wy[a] * r1;
            d_lon_lon += wy[a] * r2;
            d_lat += dwy[a] * r0;
            d_lat_lon += dwy[a] * r1;
            d_lat_lat += d2wy[a] * r0;
        }
        let (hx, hy) = (spline.cols_per_rad, spline.rows_per_rad);
        CoastSample {
            distance_m: value,
            d_lat: lat_sign * d_lat * hy,
            d_lon: d_lon * hx,
            d_lat_lat: d_lat_lat * hy * hy,
            d_lat_lon: lat_sign * d_lat_lon * hx * hy,
            d_lon_lon: d_lon_lon * hx * hx,
        }
    }
}

/// `coast_distance(lat, lon) -> [m]`: the builtin around a loaded [`CoastField`].
#[derive(Clone, Debug)]
pub struct CoastDistance {
    field: CoastField,
}

impl CoastDistance {
    pub fn new(field: CoastField) -> Self {
        CoastDistance { field }
    }

    pub fn field(&self) -> &CoastField {
        &self.field
    }
}

impl Builtin for CoastDistance {
    fn name(&self) -> &str {
        "coast_distance"
    }

    fn n_args(&self) -> usize {
        2
    }

    /// Arguments (lat, lon) [rad]; Hessian [f_lat_lat, f_lon_lat, f_lon_lon].
    fn eval(&self, args: &[f64], grad: &mut [f64], hess: &mut [f64]) -> Result<f64, String> {
        check_buffers("coast_distance", 2, args, grad, hess)?;
        let sample = self.field.eval(args[0], args[1]);
        grad[0] = sample.d_lat;
        grad[1] = sample.d_lon;
        hess[0] = sample.d_lat_lat;
        hess[1] = sample.d_lat_lon;
        hess[2] = sample.d_lon_lon;
        Ok(sample.distance_m)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn header(n_lat: usize, n_lon: usize) -> CoastFieldHeader {
        CoastFieldHeader {
            n_lat,
            n_lon,
            unit_m: 1.0,
            continent_min_area_km2: 7e6,
            island_min_area_km2: f64::INFINITY,
        }
    }

    /// A smooth function on the sphere (a linear function of the unit vector) sampled on the
    /// grid: the interpolant must reproduce it between nodes, through the poles and the wrap.
    fn smooth(lat: f64, lon: f64) -> f64 {
        1000.0 * (lat.cos() * lon.cos() + 2.0 * lat.cos() * lon.sin() + 0.5 * lat.sin())
    }

    #[test]
    fn interpolates_nodes_and_follows_a_smooth_spherical_function() {
        let (n_lat, n_lon) = (91, 180);
        let mut samples = Vec::new();
        for i in 0..n_lat {
            for j in 0..n_lon {
                let lat = -std::f64::consts::FRAC_PI_2 + i as f64 * std::f64::consts::PI / 90.0;
                let lon = -std::f64::consts::PI + j as f64 * std::f64::consts::PI / 90.0;
                samples.push(smooth(lat, lon));
            }
        }
        let field = CoastField::from_samples(header(n_lat, n_lon), samples.clone());
        for (i, j) in [(0, 0), (1, 7), (45, 90), (89, 179), (90, 33)] {
            let lat = -std::f64::consts::FRAC_PI_2 + i as f64 * std::f64::consts::PI / 90.0;
            let lon = -std::f64::consts::PI + j as f64 * std::f64::consts::PI / 90.0;
            let got = field.eval(lat, lon).distance_m;
            assert!(
                (got - samples[i * n_lon + j]).abs() < 1e-4,
                "node ({i}, {j}): {got}"
            );
        }
        for (lat, lon) in [
            (0.3, 1.0),
            (-1.5607, 2.0),
            (1.569, -3.1),
            (0.01, 3.0),
            (-0.7, 7.0),
        ] {
            let got = field.eval(lat, lon).distance_m;
            assert!(
                (got - smooth(lat, lon)).abs() < 2e-3,
                "({lat}, {lon}): {got} vs {}",
                smooth(lat, lon)
            );
        }
    }

    #[test]
    fn encode_then_decode_round_trips_the_header_and_rejects_bad_input() {
        let h = header(5, 8);
        let bytes = encode_field(&h, &[3.0; 40]);
        let field = CoastField::from_bytes(&bytes).expect("valid field");
        assert_eq!(field.header(), &h);
        assert!((field.eval(0.2, 0.3).distance_m - 3.0).abs() < 1e-6);
        assert_eq!(
            CoastField::from_bytes(&bytes[..10]).unwrap_err(),
            CoastFieldError::TooShort(10)
        );
        assert!(matches!(
            CoastField::from_bytes(&bytes[..bytes.len() - 2]),
            Err(CoastFieldError::WrongLength { .. })
        ));
        let mut bad = bytes.clone();
        bad[0] = b'X';
        assert_eq!(
            CoastField::from_bytes(&bad).unwrap_err(),
            CoastFieldError::BadMagic
        );
        let odd = encode_field(&header(5, 9), &[0.0; 45]);
        assert!(matches!(
            CoastField::from_bytes(&odd),
            Err(CoastFieldError::BadGrid { .. })
        ));
    }
}
