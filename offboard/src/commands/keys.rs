//! `keygen` (a fresh weights signing key, owner-only) and `public-key` (of the configured one).

use super::ConfigFolder;
use anyhow::Context;
use std::path::Path;
use terrapn_protocol::WeightsSigner;

pub fn keygen(out: &Path) -> anyhow::Result<()> {
    let signer = WeightsSigner::generate();
    write_secret(
        out,
        &format!(
            "# TerraPN weights signing key. Keep it secret.\n{}\n",
            signer.secret_hex()
        ),
    )?;
    println!("{}", signer.public_hex());
    Ok(())
}

pub fn public_key(ctx: &ConfigFolder) -> anyhow::Result<()> {
    let config = ctx.load()?;
    let signer = WeightsSigner::from_file(&config.link.signing_key_path(&ctx.dir)?)?;
    println!("{}", signer.public_hex());
    Ok(())
}

/// Create `path` readable by its owner only (0600, whatever the umask), refusing to overwrite one.
fn write_secret(path: &Path, text: &str) -> anyhow::Result<()> {
    terrapn_core::durable::write_secret(path, text.as_bytes()).with_context(|| {
        format!(
            "creating {} (an existing key is never overwritten)",
            path.display()
        )
    })
}

#[cfg(test)]
mod tests {
    use super::*;
    use std::os::unix::fs::PermissionsExt;

    #[test]
    fn a_secret_is_owner_only_and_never_overwritten() {
        let dir = tempfile::tempdir().expect("tmp");
        let path = dir.path().join("trainer.key");
        write_secret(&path, "secret\n").expect("write");
        let mode = std::fs::metadata(&path).expect("meta").permissions().mode() & 0o777;
        assert_eq!(mode, 0o600, "mode {mode:o}");
        assert!(write_secret(&path, "other\n").is_err());
        assert_eq!(std::fs::read_to_string(&path).expect("read"), "secret\n");
    }
}
