//! The coastline polylines drawn under ground tracks, read from the bytes of
//! `stdlib/data/coast_lines.json` (written by `coastgen`, format in docs/builtins.md:
//! `{"source", "units", "lines": [{"kind", "area_km2", "points": [[lon, lat], ...]}]}`,
//! degrees).
//!
//! Owns only the reading of that format; where the bytes come from (embedded stdlib or
//! `OCP_STDLIB`) is the caller's business (`Session::coast_lines`). Does no IO.

use serde::Deserialize;

/// Every coast polyline, in file order.
#[derive(Clone, Debug, Default, PartialEq)]
pub struct CoastLines {
    /// Where the data come from (attribution), as the file says.
    pub source: String,
    pub lines: Vec<CoastLine>,
}

/// One polyline: (lon, lat) vertices [deg]; it may cross the antimeridian (a longitude step
/// of more than 180°), where a plot must split it.
#[derive(Clone, Debug, PartialEq)]
pub struct CoastLine {
    /// `continent` or `island`.
    pub kind: String,
    pub area_km2: f64,
    pub points: Vec<(f64, f64)>,
}

/// Why the coast line bytes were rejected.
#[derive(Debug, thiserror::Error)]
pub enum CoastLinesError {
    #[error("coast lines: {0}")]
    Json(#[from] serde_json::Error),
}

#[derive(Deserialize)]
struct FileWire {
    #[serde(default)]
    source: String,
    lines: Vec<LineWire>,
}

#[derive(Deserialize)]
struct LineWire {
    #[serde(default)]
    kind: String,
    #[serde(default)]
    area_km2: f64,
    points: Vec<[f64; 2]>,
}

impl CoastLines {
    /// Parses the JSON bytes of a coast lines file.
    pub fn from_json(bytes: &[u8]) -> Result<CoastLines, CoastLinesError> {
        let file: FileWire = serde_json::from_slice(bytes)?;
        Ok(CoastLines {
            source: file.source,
            lines: file
                .lines
                .into_iter()
                .map(|line| CoastLine {
                    kind: line.kind,
                    area_km2: line.area_km2,
                    points: line
                        .points
                        .into_iter()
                        .map(|[lon, lat]| (lon, lat))
                        .collect(),
                })
                .collect(),
        })
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn reads_the_coastgen_format() {
        let text = br#"{"source":"test","units":"degrees (lon, lat)","lines":[
{"kind":"island","area_km2":12,"points":[[1,2],[3.5,-4]]}
]}"#;
        let coast = CoastLines::from_json(text).expect("valid coast lines");
        assert_eq!(coast.source, "test");
        assert_eq!(coast.lines.len(), 1);
        assert_eq!(coast.lines[0].points, vec![(1.0, 2.0), (3.5, -4.0)]);
        assert!(CoastLines::from_json(b"{\"lines\": 3}").is_err());
    }
}
