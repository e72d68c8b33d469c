//! The real datasets through `terrapn-eval labels`: figures on the shipped fixtures, and a broken
//! file named with its line.

use std::process::Command;

fn labels_json(args: &[&str]) -> serde_json::Value {
    let root = std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("..");
    let out = Command::new(env!("CARGO_BIN_EXE_terrapn-eval"))
        .args(["labels", "--json"])
        .args(args)
        .current_dir(&root)
        .output()
        .expect("run");
    assert!(out.status.success(), "{}", String::from_utf8_lossy(&out.stderr));
    serde_json::from_slice(&out.stdout).expect("json")
}

/// The real-data commands on the shipped fixtures and, when present, on every run in ../shared/data.
#[test]
fn labels_command_on_real_husky_runs_ranks_asphalt_above_flooring() {
    let mut dirs = vec!["fixtures/imu-borealtc".to_string()];
    if std::path::Path::new(env!("CARGO_MANIFEST_DIR"))
        .join("../../shared/data/imu-borealtc")
        .exists()
    {
        dirs.push("../shared/data/imu-borealtc".into());
    }
    let root = std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("..");
    let median = |surface: &str| -> Vec<f64> {
        let mut out = Vec::new();
        for d in &dirs {
            let Ok(entries) = std::fs::read_dir(root.join(d).join(surface)) else {
                continue;
            };
            let mut imus: Vec<String> = entries
                .filter_map(|e| e.ok())
                .map(|e| e.file_name().to_string_lossy().into_owned())
                .filter(|n| n.starts_with("imu_"))
                .collect();
            imus.sort();
            for imu in imus {
                let pro = imu.replace("imu_", "pro_");
                let v = labels_json(&[
                    "--imu-csv",
                    &format!("{d}/{surface}/{imu}"),
                    "--wheel-csv",
                    &format!("{d}/{surface}/{pro}"),
                ]);
                assert!(v["moving_windows"].as_u64().expect("moving_windows") > 0);
                assert!(v["windows"].as_array().is_some_and(|w| !w.is_empty()));
                out.push(v["median_pc1"].as_f64().expect("median_pc1"));
            }
        }
        out
    };
    let (asphalt, flooring) = (median("ASPHALT"), median("FLOORING"));
    assert!(!asphalt.is_empty() && !flooring.is_empty());
    assert!(
        asphalt.iter().all(|a| flooring.iter().all(|f| a > f)),
        "asphalt {asphalt:?} vs flooring {flooring:?}"
    );
}

#[test]
fn labels_command_on_a_real_carmen_log_prints_the_odometry_errors() {
    let v = labels_json(&["--carmen", "fixtures/lidar-carmen/intel-corrected.log.gz"]);
    let d = v["median_abs_d_error"].as_f64().expect("median_abs_d_error");
    let t = v["median_abs_theta_error"]
        .as_f64()
        .expect("median_abs_theta_error");
    assert!(d > 0.0 && d < 0.2 && t < 0.2, "{v}");
}

#[test]
fn labels_command_names_a_broken_csv_and_its_line() {
    let tmp = tempfile::tempdir().expect("tmp");
    let f = tmp.path().join("imu.csv");
    std::fs::write(
        &f,
        "time,wx,wy,wz,ax,ay,az\n0.0,0,0,0,0,0,9.8\n0.01,0,zero,0,0,0,9.8\n",
    )
    .expect("write");
    let root = std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("..");
    let out = Command::new(env!("CARGO_BIN_EXE_terrapn-eval"))
        .args(["labels", "--imu-csv"])
        .arg(&f)
        .current_dir(root)
        .output()
        .expect("run");
    assert!(!out.status.success());
    let err = String::from_utf8_lossy(&out.stderr);
    assert!(err.contains("imu.csv") && err.contains("line 3"), "{err}");
}
