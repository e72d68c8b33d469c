//! The collection drive's seed is the only source of its randomness, so `terrapn-eval demo --seed S`
//! makes jobs independent and repeatable (issue 34): the same seed labels the same samples, another
//! seed other ones. And far patches (`labels.toml: far_patch_distances`) are labelled like the
//! centre-bottom patch, without displacing it.

use terrapn_tests::harness::{collect_samples as collect, config_copy, light, repo_root};

#[test]
fn the_same_seed_labels_the_same_samples_and_another_seed_others() {
    // A collection keeps about half a core busy (measured alone: 12.6 s of CPU over 22.7 s), and
    // nothing here is timed, so this binary's two tests overlap.
    let _light = light();
    let tmp = tempfile::tempdir().expect("tmp");
    let config = repo_root().join("config");
    let a = collect(&config, 0.5, 3, tmp.path(), "a");
    let b = collect(&config, 0.5, 3, tmp.path(), "b");
    let c = collect(&config, 0.5, 4, tmp.path(), "c");
    assert!(
        a.len() >= 10,
        "30 simulated seconds labelled only {} samples",
        a.len()
    );
    // The spool's epoch is random per spool; the samples themselves (seq, time, pixels, velocities,
    // label) must not be.
    assert_eq!(a.len(), b.len(), "same seed, another number of samples");
    assert!(a == b, "same seed, other samples");
    assert!(a != c, "seeds 3 and 4 labelled the same samples");
}

#[test]
fn far_patches_are_labelled_beside_the_centre_bottom_one() {
    let _light = light();
    let tmp = tempfile::tempdir().expect("tmp");
    // The shipped config cuts far patches; the same drive without them is the reference.
    let near_config = config_copy(&[(
        "labels.toml",
        "far_patch_distances = [3.5, 7.0, 9.5]",
        "far_patch_distances = []",
    )]);
    // The first half minute is mostly turning onto the tour: a minute crosses far ground.
    let near = collect(near_config.path(), 1.0, 5, tmp.path(), "near");
    let far = collect(&repo_root().join("config"), 1.0, 5, tmp.path(), "far");
    // Every near sample is still there, and the far patches add samples whose pixels differ from
    // every near patch (another part of the frame).
    let far_only = far
        .iter()
        .filter(|s| !near.iter().any(|n| n.patch_rgb == s.patch_rgb))
        .count();
    assert!(
        far.len() > near.len() && far_only > 0,
        "with far patches {} samples, without {}",
        far.len(),
        near.len()
    );
    for s in &near {
        assert!(
            far.iter()
                .any(|f| f.patch_rgb == s.patch_rgb && f.label == s.label),
            "a near sample at t = {} is missing with far patches on",
            s.t
        );
    }
}
