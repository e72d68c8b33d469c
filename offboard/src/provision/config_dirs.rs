//! A provisioned config folder starts as a copy of a base one (every TOML, worlds and scenarios,
//! the plain Zenoh sessions), without its development secrets (`keys/`, `zenoh/tls/`, the
//! `*-secure.json5` sessions that point at them), with the paths that were relative to the base
//! folder made absolute, and with the link's identity lines replaced.

use std::path::{Path, PathBuf};

#[derive(Debug, thiserror::Error)]
pub enum CopyError {
    #[error("{path}: {source}")]
    Io {
        path: PathBuf,
        #[source]
        source: std::io::Error,
    },
}

fn io(path: &Path) -> impl FnOnce(std::io::Error) -> CopyError + '_ {
    move |source| CopyError::Io {
        path: path.to_path_buf(),
        source,
    }
}

/// Whether a base file stays behind: development secrets and the sessions that use them.
fn left_out(rel: &Path) -> bool {
    let s = rel.to_string_lossy();
    s.starts_with("keys") || s.starts_with("zenoh/tls") || s.ends_with("-secure.json5")
}

/// Copy `base` into `dest` (created), leaving out development secrets.
pub fn copy_config(base: &Path, dest: &Path) -> Result<(), CopyError> {
    let base_abs = base.canonicalize().map_err(io(base))?;
    copy_tree(&base_abs, &base_abs, dest)?;
    absolute_texture_dirs(&base_abs, &dest.join("surfaces.toml"))
}

fn copy_tree(root: &Path, dir: &Path, dest_root: &Path) -> Result<(), CopyError> {
    for entry in std::fs::read_dir(dir).map_err(io(dir))? {
        let path = entry.map_err(io(dir))?.path();
        let rel = path.strip_prefix(root).unwrap_or(&path);
        if left_out(rel) {
            continue;
        }
        let to = dest_root.join(rel);
        if path.is_dir() {
            std::fs::create_dir_all(&to).map_err(io(&to))?;
            copy_tree(root, &path, dest_root)?;
        } else {
            if let Some(parent) = to.parent() {
                std::fs::create_dir_all(parent).map_err(io(parent))?;
            }
            std::fs::copy(&path, &to).map_err(io(&to))?;
        }
    }
    Ok(())
}

/// `texture_dir = "../assets/…"` is relative to the config folder: point it at the base's.
fn absolute_texture_dirs(base: &Path, surfaces: &Path) -> Result<(), CopyError> {
    let text = std::fs::read_to_string(surfaces).map_err(io(surfaces))?;
    let mut out = String::with_capacity(text.len());
    for line in text.lines() {
        let rewritten = line
            .trim_start()
            .strip_prefix("texture_dir")
            .and_then(|rest| rest.trim_start().strip_prefix('='))
            .and_then(|v| v.trim().strip_prefix('"'))
            .and_then(|v| v.split_once('"'))
            .filter(|(path, _)| Path::new(path).is_relative())
            .map(|(path, rest)| {
                let abs = base.join(path);
                let abs = abs.canonicalize().unwrap_or(abs);
                format!("texture_dir = {:?}{rest}", abs.display().to_string())
            });
        out.push_str(rewritten.as_deref().unwrap_or(line));
        out.push('\n');
    }
    std::fs::write(surfaces, out).map_err(io(surfaces))
}

/// Replace the top-level `key = …` line of a TOML file with `key = value` (a TOML literal), keeping
/// the rest, comments included; `None` removes the line. A key the file lacks (`config/link.toml`
/// names no `signing_key`: it is the robot's folder) is added before the first table; removing one
/// it lacks leaves the file as it was.
pub fn set_toml_line(file: &Path, key: &str, value: Option<&str>) -> Result<(), CopyError> {
    let text = std::fs::read_to_string(file).map_err(io(file))?;
    let mut found = false;
    let mut out = String::with_capacity(text.len());
    for line in text.lines() {
        let is_key = line
            .strip_prefix(key)
            .is_some_and(|rest| rest.trim_start().starts_with('='));
        if is_key {
            found = true;
            if let Some(v) = value {
                out.push_str(&format!("{key} = {v}\n"));
            }
        } else {
            out.push_str(line);
            out.push('\n');
        }
    }
    if let (false, Some(v)) = (found, value) {
        let first_table = out
            .lines()
            .scan(0, |at, line| {
                let start = *at;
                *at += line.len() + 1;
                Some((start, line))
            })
            .find(|(_, line)| line.trim_start().starts_with('['))
            .map_or(out.len(), |(start, _)| start);
        out.insert_str(first_table, &format!("{key} = {v}\n"));
    }
    std::fs::write(file, out).map_err(io(file))
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_copy_leaves_the_development_secrets_behind_and_still_loads() {
        // The shipped config/ holds no secret any more: give a base the kinds a user's folder may
        // have (a key, TLS material, a session that points at it) and check none is copied.
        let tmp = tempfile::tempdir().expect("tmp");
        let base = tmp.path().join("base");
        copy_config(&Path::new(env!("CARGO_MANIFEST_DIR")).join("../config"), &base).expect("base");
        std::fs::create_dir_all(base.join("keys")).expect("keys/");
        std::fs::write(base.join("keys/trainer.key"), "secret").expect("key");
        std::fs::create_dir_all(base.join("zenoh/tls")).expect("tls/");
        std::fs::write(base.join("zenoh/tls/trainer-key.pem"), "secret").expect("pem");
        std::fs::write(base.join("zenoh/robot-secure.json5"), "{}").expect("json5");
        let dest = tmp.path().join("r1");
        copy_config(&base, &dest).expect("copy");
        assert!(!dest.join("keys").exists());
        assert!(!dest.join("zenoh/tls").exists());
        assert!(!dest.join("zenoh/robot-secure.json5").exists());
        assert!(dest.join("scenarios/scenario-1.toml").exists());
        set_toml_line(&dest.join("link.toml"), "robot_id", Some("\"r1\"")).expect("robot_id");
        set_toml_line(&dest.join("link.toml"), "signing_key", None).expect("signing_key");
        let set = terrapn_core::config::ConfigSet::load(&dest).expect("the copy loads");
        assert_eq!(set.link.robot_id, "r1");
        assert_eq!(set.link.signing_key, None);
        // A key the file lacks is added, and the file still loads with it.
        set_toml_line(&dest.join("link.toml"), "signing_key", Some("\"keys/k.key\"")).expect("add");
        let set = terrapn_core::config::ConfigSet::load(&dest).expect("loads with the key");
        assert_eq!(set.link.signing_key.as_deref(), Some("keys/k.key"));
        let textures = &set.surfaces.surfaces[0].texture_dir;
        assert!(
            Path::new(textures).is_absolute() && Path::new(textures).exists(),
            "{textures}"
        );
        // Removing a key the file lacks leaves it as it was (the state asked for already holds).
        let before = std::fs::read_to_string(dest.join("link.toml")).expect("read");
        set_toml_line(&dest.join("link.toml"), "no_such_key", None).expect("absent: nothing to remove");
        assert_eq!(
            std::fs::read_to_string(dest.join("link.toml")).expect("read"),
            before
        );
    }
}
