//! Helpers shared by the integration tests.
#![allow(dead_code)]

use std::path::{Path, PathBuf};

/// The project's `shared/` folder (real robots, references), beside the checkout.
pub fn shared() -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).join("../shared")
}

pub fn examples() -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).join("examples")
}

/// A fresh empty folder under the target dir for files a test writes.
pub fn scratch_dir(name: &str) -> PathBuf {
    let d = Path::new(env!("CARGO_TARGET_TMPDIR")).join(name);
    let _ = std::fs::remove_dir_all(&d);
    std::fs::create_dir_all(&d).expect("scratch dir");
    d
}

/// A valid small cell around the UR5e of `shared/robots`, as YAML text.
pub fn ur5e_cell_yaml() -> String {
    let urdf = shared().join("robots/ur5e/ur5e.urdf");
    format!(
        r#"riskrl: 1
name: ur5e-test
grid: {{ origin: [-1.5, -1.5], size: [3.0, 3.0], cell: 0.05 }}
robot:
  urdf: {urdf}
  base: {{ xyz: [0, 0, 0.8], rpy: [0, 0, 0] }}
  tcp: {{ link: tool0, xyz: [0, 0, 0.1] }}
  geometry: collision
  surface_points: 800
  payload: 2.0
  moving_mass: auto
  contact_area: 1.0e-4
  stopping:
    reaction_time: 0.05
    joints:
      shoulder_pan_joint:  {{ time: 0.244, angle: 0.31, at_speed: 3.14 }}
      shoulder_lift_joint: {{ time: 0.530, angle: 0.70, at_speed: 3.14 }}
      elbow_joint:         {{ time: 0.164, angle: 0.22, at_speed: 3.14 }}
trajectory:
  joints: [shoulder_pan_joint, shoulder_lift_joint, elbow_joint, wrist_1_joint, wrist_2_joint, wrist_3_joint]
  waypoints:
    - [0.0, 0.0, -1.57, 1.57, -1.57, -1.57, 0.0]
    - [1.5, 1.2, -1.2, 1.3, -1.6, -1.57, 0.0]
    - [3.0, 0.0, -1.57, 1.57, -1.57, -1.57, 0.0]
  interpolation: linear
  frames: 20
components:
  - {{ name: table, box: {{ min: [0.3, -0.4, 0.0], max: [0.9, 0.4, 0.8] }} }}
  - {{ name: pillar, cylinder: {{ center: [-1.0, 1.0], radius: 0.15, height: 2.0 }} }}
  - {{ name: conveyor, polygon: [[-1.2, -1.2], [-0.4, -1.2], [-0.4, -0.9], [-1.2, -0.9]], height: 0.9 }}
humans:
  clearance: 0.25
  access: border
  types:
    operator:    {{ stature: 1.75, aware: true }}
    third_party: {{ stature: 1.75, aware: false }}
areas:
  - {{ name: station, human: operator, polygon: [[0.3, 0.5], [0.9, 0.5], [0.9, 1.0], [0.3, 1.0]], exposure: hourly }}
  - {{ name: aisle, human: third_party, polygon: [[-1.5, 1.2], [1.5, 1.2], [1.5, 1.5], [-1.5, 1.5]], exposure: weekly, during: [0.0, 3.0] }}
mandatory_access:
  - {{ name: loading, polygon: [[1.0, -0.3], [1.3, -0.3], [1.3, 0.3], [1.0, 0.3]] }}
"#,
        urdf = urdf.display()
    )
}

/// Writes `yaml` as `cell.yaml` in a scratch folder and returns its path.
pub fn write_cell(dir_name: &str, yaml: &str) -> PathBuf {
    let d = scratch_dir(dir_name);
    let p = d.join("cell.yaml");
    std::fs::write(&p, yaml).expect("write cell");
    p
}

/// Runs the `riskrl` binary with `args`, killing it after `limit`: (exit code, stdout,
/// stderr, time taken), the code `None` when it was killed. Both pipes are read on
/// their own threads, so that a flood of output cannot block the child.
pub fn run_bounded<S: AsRef<std::ffi::OsStr>>(
    args: &[S],
    limit: std::time::Duration,
) -> (Option<i32>, Vec<u8>, String, std::time::Duration) {
    run_bounded_with_env(args, &[], limit)
}

/// [`run_bounded`] with environment variables set for the child.
pub fn run_bounded_with_env<S: AsRef<std::ffi::OsStr>>(
    args: &[S],
    env: &[(&str, &str)],
    limit: std::time::Duration,
) -> (Option<i32>, Vec<u8>, String, std::time::Duration) {
    use std::io::Read;
    use std::process::{Command, Stdio};
    let start = std::time::Instant::now();
    let mut child = Command::new(env!("CARGO_BIN_EXE_riskrl"))
        .args(args)
        .envs(env.iter().copied())
        .stdout(Stdio::piped())
        .stderr(Stdio::piped())
        .spawn()
        .expect("run riskrl");
    let drain = |mut r: Box<dyn Read + Send>| {
        std::thread::spawn(move || {
            let mut b = Vec::new();
            let _ = r.read_to_end(&mut b);
            b
        })
    };
    let out = drain(Box::new(child.stdout.take().unwrap()));
    let err = drain(Box::new(child.stderr.take().unwrap()));
    let code = loop {
        if let Some(status) = child.try_wait().expect("wait for riskrl") {
            break status.code();
        }
        if start.elapsed() > limit {
            let _ = child.kill();
            let _ = child.wait();
            break None;
        }
        std::thread::sleep(std::time::Duration::from_millis(5));
    };
    let elapsed = start.elapsed();
    let stdout = out.join().unwrap();
    let stderr = String::from_utf8_lossy(&err.join().unwrap()).into_owned();
    (code, stdout, stderr, elapsed)
}

/// A refusal as every table of bad input expects it: exit 2, nothing on stdout, one
/// line on stderr holding each of `expect`.
pub fn assert_refused(what: &str, code: Option<i32>, stdout: &str, stderr: &str, expect: &[&str]) {
    assert_eq!(code, Some(2), "{what}: {stderr}");
    assert!(stdout.is_empty(), "{what}: stdout {stdout}");
    assert_eq!(stderr.trim_end().lines().count(), 1, "{what}: {stderr}");
    for e in expect {
        assert!(stderr.contains(e), "{what}: `{e}` not in {stderr}");
    }
}
