//! `novelty --patches-out DIR`: the patches the novelty benchmark scored, on disk, for analyses
//! outside this program (`evaluation/scripts/novelty_limits.py`).
//!
//! Why NumPy's `.npy` and a JSON index: both are read by any Python without a parser of ours, and
//! the index carries this program's own appearance statistics of each patch, so an independent
//! implementation of them can be checked against these before it is trusted on other patches (the
//! collection stores).
//!
//! `patches.npy`: uint8 [N, n, n, 3], row-major RGB. `patches.json`: N rows in the same order, each
//! {surface, trained, band, distance_m, view, features}.

use super::novelty::BandedPatch;
use serde::Serialize;
use std::collections::BTreeMap;
use std::path::Path;
use terrapn_costnet::appearance::appearance_features;
use terrapn_costnet::APPEARANCE_FEATURES;

/// One scored patch: where it was cut, and its pixels.
pub struct PatchRecord<'a> {
    pub surface: &'a str,
    pub trained: bool,
    pub band: usize,
    pub distance_m: f64,
    pub view: usize,
    pub rgb: &'a [u8],
}

#[derive(Serialize)]
struct IndexRow<'a> {
    surface: &'a str,
    trained: bool,
    band: usize,
    distance_m: f64,
    view: usize,
    features: [f32; APPEARANCE_FEATURES],
}

/// A version-1.0 `.npy` header for a C-ordered uint8 array of `shape`: magic, version, length, and a
/// dict padded with spaces and a newline so the data starts at a multiple of 64 bytes (the format's
/// own rule).
pub fn npy_header(shape: &[usize]) -> Vec<u8> {
    let dims = shape.iter().map(|d| format!("{d}, ")).collect::<String>();
    let mut dict = format!("{{'descr': '|u1', 'fortran_order': False, 'shape': ({dims}), }}");
    let unpadded = 10 + dict.len() + 1;
    dict.push_str(&" ".repeat(unpadded.next_multiple_of(64) - unpadded));
    dict.push('\n');
    let mut out = b"\x93NUMPY\x01\x00".to_vec();
    out.extend((dict.len() as u16).to_le_bytes());
    out.extend(dict.as_bytes());
    out
}

/// Write `records` (each patch n×n RGB) to `dir/patches.npy` and `dir/patches.json`.
pub fn write_patches(dir: &Path, n: usize, records: &[PatchRecord]) -> anyhow::Result<()> {
    std::fs::create_dir_all(dir).map_err(|e| anyhow::anyhow!("{}: {e}", dir.display()))?;
    let mut npy = npy_header(&[records.len(), n, n, 3]);
    let mut index = Vec::with_capacity(records.len());
    for r in records {
        anyhow::ensure!(
            r.rgb.len() == n * n * 3,
            "a {} patch has {} bytes, not {n}×{n}×3",
            r.surface,
            r.rgb.len()
        );
        npy.extend(r.rgb);
        index.push(IndexRow {
            surface: r.surface,
            trained: r.trained,
            band: r.band,
            distance_m: r.distance_m,
            view: r.view,
            features: appearance_features(r.rgb, n),
        });
    }
    let write = |name: &str, bytes: &[u8]| -> anyhow::Result<()> {
        let path = dir.join(name);
        std::fs::write(&path, bytes).map_err(|e| anyhow::anyhow!("writing {}: {e}", path.display()))
    };
    write("patches.npy", &npy)?;
    write("patches.json", &serde_json::to_vec(&index)?)
}

/// Records of every surface's patches, in the benchmark's order; `distances[slot % len]` is a
/// patch's distance and `slot / len` its view.
pub fn records<'a>(
    patches: &'a BTreeMap<String, Vec<BandedPatch>>,
    is_trained: impl Fn(&str) -> bool,
    distances: &[f64],
) -> Vec<PatchRecord<'a>> {
    let mut out = Vec::new();
    for (surface, ps) in patches {
        let trained = is_trained(surface);
        out.extend(ps.iter().map(|(band, slot, rgb)| PatchRecord {
            surface,
            trained,
            band: *band,
            distance_m: distances[slot % distances.len()],
            view: slot / distances.len(),
            rgb,
        }));
    }
    out
}

#[cfg(test)]
mod tests {
    use super::*;

    /// The header by the format's rules, worked out by hand: 10 bytes of magic, version and length,
    /// then the dict, its total a multiple of 64 ending in a newline.
    #[test]
    fn the_npy_header_follows_the_format() {
        let h = npy_header(&[2, 3, 3, 3]);
        assert_eq!(&h[..8], b"\x93NUMPY\x01\x00");
        let len = usize::from(u16::from_le_bytes([h[8], h[9]]));
        assert_eq!(h.len(), 10 + len);
        assert_eq!(h.len() % 64, 0);
        assert_eq!(h.last(), Some(&b'\n'));
        let dict = std::str::from_utf8(&h[10..]).expect("ascii");
        assert!(dict.starts_with("{'descr': '|u1', 'fortran_order': False, 'shape': (2, 3, 3, 3, ), }"));
    }

    #[test]
    fn every_patch_is_written_once_with_its_index_row() {
        let dir = tempfile::tempdir().expect("tempdir");
        let (a, b) = (vec![10u8; 4 * 4 * 3], vec![200u8; 4 * 4 * 3]);
        let rows = [
            PatchRecord {
                surface: "mud",
                trained: false,
                band: 2,
                distance_m: 9.0,
                view: 1,
                rgb: &a,
            },
            PatchRecord {
                surface: "grass",
                trained: true,
                band: 0,
                distance_m: 1.2,
                view: 0,
                rgb: &b,
            },
        ];
        write_patches(dir.path(), 4, &rows).expect("written");
        let npy = std::fs::read(dir.path().join("patches.npy")).expect("npy");
        let header = npy_header(&[2, 4, 4, 3]).len();
        assert_eq!(npy.len(), header + 2 * 48);
        assert_eq!(&npy[header..header + 48], a.as_slice());
        assert_eq!(&npy[header + 48..], b.as_slice());
        let index: serde_json::Value =
            serde_json::from_slice(&std::fs::read(dir.path().join("patches.json")).expect("json"))
                .expect("parses");
        assert_eq!(index[0]["surface"], "mud");
        assert_eq!(index[1]["trained"], true);
        assert_eq!(index[0]["distance_m"], 9.0);
        let short = [PatchRecord {
            surface: "mud",
            trained: false,
            band: 0,
            distance_m: 1.0,
            view: 0,
            rgb: &a[..5],
        }];
        assert!(write_patches(dir.path(), 4, &short).is_err());
    }
}
