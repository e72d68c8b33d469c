//! Files that must survive a power loss whole: written beside their final name, flushed to disk,
//! renamed over it, and the folder flushed so the rename itself is durable. A crash leaves either
//! the old file or the new one, never a mix.

use std::io::Write;
use std::path::Path;

/// Replace `path` with `bytes`, durably.
pub fn write_atomic(path: &Path, bytes: &[u8]) -> std::io::Result<()> {
    let tmp = tmp_path(path);
    {
        let mut f = std::fs::File::create(&tmp)?;
        f.write_all(bytes)?;
        f.sync_all()?;
    }
    rename_durably(&tmp, path)
}

/// Flush a finished temporary file, rename it to `to`, and flush the folder.
pub fn rename_durably(from: &Path, to: &Path) -> std::io::Result<()> {
    std::fs::File::open(from)?.sync_all()?;
    std::fs::rename(from, to)?;
    sync_dir(to)
}

/// Create `path` owner-only (0600) with `bytes`, flushed; an existing file is an error, never
/// overwritten (a key that was there may be the only copy).
pub fn write_secret(path: &Path, bytes: &[u8]) -> std::io::Result<()> {
    use std::os::unix::fs::OpenOptionsExt;
    let mut f = std::fs::OpenOptions::new()
        .write(true)
        .create_new(true)
        .mode(0o600)
        .open(path)?;
    f.write_all(bytes)?;
    f.sync_all()?;
    sync_dir(path)
}

/// The file in a folder of generations naming the complete one.
const CURRENT: &str = "CURRENT";

/// Where the files of a multi-file unit (a checkpoint) live: the generation `<top>/CURRENT` names, or
/// `top` itself (units written before generations, or none yet).
pub fn current_generation(top: &Path) -> std::path::PathBuf {
    std::fs::read_to_string(top.join(CURRENT))
        .ok()
        .map(|name| name.trim().to_string())
        .filter(|name| name.starts_with("gen-") && !name.contains('/'))
        .map(|name| top.join(name))
        .filter(|dir| dir.is_dir())
        .unwrap_or_else(|| top.to_path_buf())
}

/// Make `<top>/<name>` (a `gen-…` folder whose files are already flushed) the current generation,
/// atomically, then remove the others. A crash before the switch leaves the previous generation
/// current and whole; after it, the new one.
pub fn commit_generation(top: &Path, name: &str) -> std::io::Result<()> {
    write_atomic(&top.join(CURRENT), format!("{name}\n").as_bytes())?;
    for entry in std::fs::read_dir(top)?.flatten() {
        let other = entry.file_name();
        let other = other.to_string_lossy();
        if other.starts_with("gen-") && other != name {
            // Best effort: a leftover generation only costs disk.
            let _ = std::fs::remove_dir_all(entry.path());
        }
    }
    Ok(())
}

fn sync_dir(path: &Path) -> std::io::Result<()> {
    match path.parent() {
        Some(dir) if !dir.as_os_str().is_empty() => std::fs::File::open(dir)?.sync_all(),
        _ => std::fs::File::open(".")?.sync_all(),
    }
}

fn tmp_path(path: &Path) -> std::path::PathBuf {
    let mut name = path.file_name().unwrap_or_default().to_os_string();
    name.push(".tmp");
    path.with_file_name(name)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_file_is_replaced_whole_and_no_temporary_is_left() {
        let dir = tempfile::tempdir().expect("tmp");
        let path = dir.path().join("state.json");
        write_atomic(&path, b"old").expect("write");
        write_atomic(&path, b"new").expect("replace");
        assert_eq!(std::fs::read(&path).expect("read"), b"new");
        let names: Vec<_> = std::fs::read_dir(dir.path())
            .expect("ls")
            .flatten()
            .map(|e| e.file_name())
            .collect();
        assert_eq!(names, vec![std::ffi::OsString::from("state.json")]);
    }

    #[test]
    fn a_generation_becomes_current_only_when_committed_and_replaces_the_old_one() {
        let dir = tempfile::tempdir().expect("tmp");
        let top = dir.path();
        assert_eq!(
            current_generation(top),
            top,
            "no generation yet: the folder itself"
        );
        for (name, step) in [("gen-1", "1"), ("gen-2", "2")] {
            std::fs::create_dir(top.join(name)).expect("mkdir");
            write_atomic(&top.join(name).join("state.json"), step.as_bytes()).expect("write");
        }
        commit_generation(top, "gen-1").expect("commit 1");
        // gen-2 is written but not committed (a crash before the switch): gen-1 stays current,
        // and the commit of gen-1 removed the other folder.
        assert_eq!(current_generation(top), top.join("gen-1"));
        assert!(!top.join("gen-2").exists());
        std::fs::create_dir(top.join("gen-3")).expect("mkdir");
        write_atomic(&top.join("gen-3/state.json"), b"3").expect("write");
        assert_eq!(current_generation(top), top.join("gen-1"));
        commit_generation(top, "gen-3").expect("commit 3");
        assert_eq!(current_generation(top), top.join("gen-3"));
        assert!(!top.join("gen-1").exists(), "the old generation is gone");
        // A CURRENT that names something unsafe or missing is not followed.
        std::fs::write(top.join(CURRENT), "../elsewhere\n").expect("write");
        assert_eq!(current_generation(top), top);
    }
}
