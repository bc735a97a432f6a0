//! The mission snapshot harness: every `.ocp` file in `tests/missions/` is compiled, solved
//! and compared with its snapshot beside it (`NAME.snap`: the compile summary and the
//! solution's key figures) and its `// expect:` lines, through the same library code as
//! `ocp test` (`ocp::session::run_missions`). A failure prints the diff; accept a new snapshot
//! with `ocp test --update tests/missions`. How to add a mission: docs/testing.md.

use std::path::{Path, PathBuf};
use std::sync::Arc;

#[test]
fn every_mission_in_tests_missions_matches_its_snapshot() {
    let world: Arc<dyn ocp::World> = Arc::new(ocp::FsWorld::from_env());
    let dir = Path::new(env!("CARGO_MANIFEST_DIR")).join("tests/missions");
    let missions = ocp::session::find_missions(world.as_ref(), &[dir], None)
        .expect("tests/missions holds missions");
    assert!(missions.len() >= 2, "{missions:?}");
    let tests =
        ocp::session::run_missions(world, &missions, 2, &|_| {}).unwrap_or_else(|malformed| {
            panic!("malformed `// expect:` lines: {malformed:#?}");
        });
    let failures: Vec<String> = tests
        .iter()
        .filter(|t| !t.passed(false))
        .map(|t| {
            let diff = t.new_snapshot.as_ref().map_or("", |(_, d)| d.as_str());
            format!("{}:\n{}\n{diff}", t.path.display(), t.problems.join("\n"))
        })
        .collect();
    assert!(
        failures.is_empty(),
        "(accept new snapshots with `ocp test --update tests/missions`)\n{}",
        failures.join("\n")
    );
    let names: Vec<PathBuf> = tests.iter().map(|t| t.path.clone()).collect();
    assert_eq!(names, missions, "every mission ran, in order");
}
