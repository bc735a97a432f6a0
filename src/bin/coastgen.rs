//! `coastgen`: regenerates the coast field (`coast_field.bin`) and the coastline polylines
//! (`coast_lines.json`) shipped in `stdlib/data/` from the Natural Earth land TopoJSON.
//!
//! All the computation is in `ocp::builtins::coastgen`; this binary only parses arguments,
//! reads the source and writes the two files.
//!
//! ```text
//! cargo run --release --bin coastgen -- \
//!     --source stdlib/data/coast_source_land-50m.json --out-dir stdlib/data
//! ```

use std::path::PathBuf;
use std::process::ExitCode;
use std::time::Instant;

use clap::Parser;
use ocp::builtins::coastgen::{
    decode_topojson, generate_field, polylines_json, Coastline, GridConfig, SelectionConfig,
    CONTINENT_MIN_AREA_KM2,
};

/// Regenerate the coast distance field and polylines from Natural Earth land polygons.
#[derive(Parser, Debug)]
#[command(name = "coastgen")]
struct Args {
    /// The world-atlas TopoJSON land file (e.g. land-50m.json).
    #[arg(long)]
    source: PathBuf,
    /// Directory receiving coast_field.bin and coast_lines.json.
    #[arg(long)]
    out_dir: PathBuf,
    /// Grid spacing in degrees (latitude and longitude); 180 and 360 must be multiples of it.
    #[arg(long, default_value_t = 0.25)]
    step_deg: f64,
    /// Also count islands of at least this area [km²] as coast (default: continents only).
    #[arg(long)]
    island_min_area_km2: Option<f64>,
    /// Polygons of at least this area [km²] are continents.
    #[arg(long, default_value_t = CONTINENT_MIN_AREA_KM2)]
    continent_min_area_km2: f64,
    /// Metres per stored unit (i16 samples).
    #[arg(long, default_value_t = 200.0)]
    unit_m: f64,
}

fn main() -> ExitCode {
    let args = Args::parse();
    match run(&args) {
        Ok(()) => ExitCode::SUCCESS,
        Err(message) => {
            eprintln!("coastgen: {message}");
            ExitCode::FAILURE
        }
    }
}

fn run(args: &Args) -> Result<(), String> {
    let n_lat_f = 180.0 / args.step_deg;
    let n_lon_f = 360.0 / args.step_deg;
    if args.step_deg.is_nan()
        || args.step_deg <= 0.0
        || (n_lat_f - n_lat_f.round()).abs() > 1e-9
        || (n_lon_f - n_lon_f.round()).abs() > 1e-9
    {
        return Err(format!(
            "step {} deg does not divide 180 and 360",
            args.step_deg
        ));
    }
    let grid = GridConfig {
        n_lat: n_lat_f.round() as usize + 1,
        n_lon: n_lon_f.round() as usize,
        unit_m: args.unit_m,
    };
    let selection = SelectionConfig {
        continent_min_area_km2: args.continent_min_area_km2,
        island_min_area_km2: args.island_min_area_km2,
    };
    let text = std::fs::read_to_string(&args.source)
        .map_err(|error| format!("cannot read {}: {error}", args.source.display()))?;
    let polygons = decode_topojson(&text).map_err(|error| error.to_string())?;
    let coastline = Coastline::new(&polygons, &selection);
    println!(
        "{} polygons, {} coast arcs selected",
        polygons.len(),
        coastline.n_arcs()
    );
    let started = Instant::now();
    let field = generate_field(&coastline, &selection, &grid).map_err(|error| error.to_string())?;
    println!(
        "{} x {} grid in {:.1} s",
        grid.n_lat,
        grid.n_lon,
        started.elapsed().as_secs_f64()
    );
    std::fs::create_dir_all(&args.out_dir)
        .map_err(|error| format!("cannot create {}: {error}", args.out_dir.display()))?;
    let field_path = args.out_dir.join("coast_field.bin");
    std::fs::write(&field_path, &field)
        .map_err(|error| format!("cannot write {}: {error}", field_path.display()))?;
    let source_name = format!(
        "Natural Earth 1:50m land via world-atlas ({}), public domain",
        args.source
            .file_name()
            .map(|name| name.to_string_lossy().into_owned())
            .unwrap_or_default()
    );
    let lines_path = args.out_dir.join("coast_lines.json");
    std::fs::write(&lines_path, polylines_json(&coastline, &source_name))
        .map_err(|error| format!("cannot write {}: {error}", lines_path.display()))?;
    println!(
        "wrote {} and {}",
        field_path.display(),
        lines_path.display()
    );
    Ok(())
}
