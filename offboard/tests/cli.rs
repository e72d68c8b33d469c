//! The real binary refuses a store that does not exist instead of creating an empty one.

use std::process::Command;

#[test]
fn stats_on_a_missing_store_is_an_error() {
    let out = Command::new(env!("CARGO_BIN_EXE_terrapn-trainer"))
        .args(["stats", "--store", "/nonexistent/store.sqlite", "--json"])
        .output()
        .expect("run");
    assert!(!out.status.success());
    assert!(String::from_utf8_lossy(&out.stderr).contains("no such store"));
}
