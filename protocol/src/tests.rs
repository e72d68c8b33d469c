//! Hand-broken payloads give typed errors; arbitrary bytes never panic; weights checks catch tampering.

use crate::examples::{sample_batch, weights_body, EXAMPLE_FLEET};
use crate::wire::{encode_with_version, HEADER_LEN};
use crate::*;
use proptest::prelude::*;

fn batch_bytes() -> Vec<u8> {
    encode(&sample_batch("husky1", 1, 3, 50)).expect("encode")
}

#[test]
fn round_trip_preserves_every_field() {
    let batch = sample_batch("husky1", 7, 4, 50);
    let bytes = encode(&batch).expect("encode");
    let (header, back) = decode::<SampleBatch>(&bytes).expect("decode");
    assert_eq!(back, batch);
    assert_eq!(header.kind, Kind::SampleBatch);
    assert_eq!(header.version, PROTOCOL_VERSION);
}

#[test]
fn truncated_payloads_are_malformed_not_panics() {
    let bytes = batch_bytes();
    for cut in [
        0,
        3,
        HEADER_LEN - 1,
        HEADER_LEN,
        HEADER_LEN + 1,
        bytes.len() / 2,
        bytes.len() - 1,
    ] {
        let err = decode::<SampleBatch>(&bytes[..cut]).expect_err("truncated");
        assert!(
            matches!(err, DecodeError::TooShort { .. } | DecodeError::Malformed { .. }),
            "cut {cut}: {err:?}"
        );
    }
}

#[test]
fn bad_magic_wrong_version_and_wrong_kind_are_named() {
    let mut bytes = batch_bytes();
    bytes[0] = b'X';
    assert_eq!(decode::<SampleBatch>(&bytes), Err(DecodeError::BadMagic));
    let other = encode_with_version(&sample_batch("husky1", 1, 1, 50), PROTOCOL_VERSION + 1).expect("encode");
    let err = decode::<SampleBatch>(&other).expect_err("version");
    assert_eq!(
        err,
        DecodeError::WrongVersion {
            got: PROTOCOL_VERSION + 1,
            ours: PROTOCOL_VERSION
        }
    );
    assert!(err.to_string().contains("protocol version"), "{err}");
    let ack = encode(&SampleAck {
        robot_id: "husky1".into(),
        epoch: 7,
        contiguous_seq: 3,
    })
    .expect("encode");
    assert!(matches!(
        decode::<SampleBatch>(&ack),
        Err(DecodeError::WrongKind { .. })
    ));
    let mut unknown = batch_bytes();
    unknown[6] = 99;
    assert_eq!(decode::<SampleBatch>(&unknown), Err(DecodeError::UnknownKind(99)));
}

#[test]
fn oversize_payload_is_refused_before_decoding() {
    let mut bytes = encode(&SampleAck {
        robot_id: "husky1".into(),
        epoch: 7,
        contiguous_seq: 3,
    })
    .expect("encode");
    bytes.resize(Kind::SampleAck.max_len() + 1, 0);
    assert!(matches!(
        decode::<SampleAck>(&bytes),
        Err(DecodeError::Oversize { .. })
    ));
}

#[test]
fn trailing_bytes_are_refused() {
    let mut bytes = encode(&SampleAck {
        robot_id: "husky1".into(),
        epoch: 7,
        contiguous_seq: 3,
    })
    .expect("encode");
    bytes.push(0);
    assert!(matches!(
        decode::<SampleAck>(&bytes),
        Err(DecodeError::TrailingBytes { .. })
    ));
}

#[test]
fn inconsistent_sample_is_invalid() {
    let mut batch = sample_batch("husky1", 1, 1, 50);
    batch.samples[0].patch_rgb.pop();
    let err = decode::<SampleBatch>(&encode(&batch).expect("encode")).expect_err("short patch");
    assert!(matches!(err, DecodeError::Invalid { .. }), "{err:?}");
    let mut batch = sample_batch("husky1", 1, 1, 50);
    batch.samples[0].label[2] = f32::NAN;
    assert!(matches!(
        decode::<SampleBatch>(&encode(&batch).expect("encode")),
        Err(DecodeError::Invalid { .. })
    ));
    let mut batch = sample_batch("husky1", 1, 1, 50);
    batch.robot_id = "a/*".into();
    assert!(matches!(
        decode::<SampleBatch>(&encode(&batch).expect("encode")),
        Err(DecodeError::Invalid { .. })
    ));
}

#[test]
fn hostile_length_prefix_does_not_allocate_unbounded() {
    // A CBOR byte string claiming 2^62 bytes, with none following.
    let mut bytes = batch_bytes()[..HEADER_LEN].to_vec();
    bytes.extend_from_slice(&[0x5b, 0x40, 0, 0, 0, 0, 0, 0, 0]);
    assert!(decode::<SampleBatch>(&bytes).is_err());
    // Deep nesting hits ciborium's recursion limit instead of the stack.
    let mut deep = batch_bytes()[..HEADER_LEN].to_vec();
    deep.extend(std::iter::repeat_n(0x81u8, 100_000));
    assert!(decode::<SampleBatch>(&deep).is_err());
}

fn signed(version: u64, signer: &WeightsSigner) -> SignedWeights {
    signer.sign(&weights_body(version, 1000)).expect("sign")
}

#[test]
fn good_weights_verify_and_pass_the_checks() {
    let signer = WeightsSigner::generate();
    let trusted = TrustedKeys::from_hex(&[signer.public_hex()]).expect("key");
    let w = signed(3, &signer);
    let bytes = encode(&w).expect("encode");
    let (_, back) = decode::<SignedWeights>(&bytes).expect("decode");
    let body = trusted.verify(&back).expect("verify");
    assert_eq!(body, weights_body(3, 1000));
    check_weights(&body, &floor(2)).expect("newer, finite, right architecture");
}

#[test]
fn tampered_weights_are_rejected_with_their_reason() {
    let signer = WeightsSigner::generate();
    let trusted = TrustedKeys::from_hex(&[signer.public_hex()]).expect("key");
    let stranger = WeightsSigner::generate();
    assert!(matches!(
        trusted.verify(&signed(3, &stranger)),
        Err(WeightsRejection::UntrustedKey(_))
    ));

    let mut wrong_hash = signed(3, &signer);
    wrong_hash.body[10] ^= 1;
    assert_eq!(trusted.verify(&wrong_hash), Err(WeightsRejection::HashMismatch));

    let mut forged = signed(3, &signer);
    forged.signature[0] ^= 1;
    assert_eq!(trusted.verify(&forged), Err(WeightsRejection::BadSignature));

    let mut nan = weights_body(4, 100);
    nan.tensors[1] = NamedTensor::from_values("b", &[2], &[0.0, f32::NAN]);
    let body = trusted
        .verify(&signer.sign(&nan).expect("sign"))
        .expect("authentic");
    assert_eq!(
        check_weights(&body, &floor(1)),
        Err(WeightsRejection::NonFinite("b".into()))
    );

    let mut other = weights_body(5, 100);
    other.architecture = "resnet50".into();
    assert!(matches!(
        check_weights(&other, &floor(1)),
        Err(WeightsRejection::ArchitectureMismatch { .. })
    ));
    assert!(matches!(
        check_weights(&weights_body(2, 100), &floor(2)),
        Err(WeightsRejection::NotNewer { .. })
    ));
}

#[test]
fn weights_made_before_the_slip_term_decode_with_it_off_and_a_malformed_one_is_refused() {
    // A body as the trainer wrote it before 2026-12-23: the same CBOR map without `slip`.
    let body = WeightsBody {
        slip: SlipCostParams {
            window_s: 1.2,
            min_travel_m: 0.15,
            from: 0.2,
            full: 0.5,
        },
        ..weights_body(3, 10)
    };
    let mut value = ciborium::Value::serialized(&body).expect("to value");
    let ciborium::Value::Map(entries) = &mut value else {
        panic!("a body is a CBOR map");
    };
    let before = entries.len();
    entries.retain(|(k, _)| k.as_text() != Some("slip"));
    assert_eq!(entries.len(), before - 1, "the body names its slip field `slip`");
    let mut old = Vec::new();
    ciborium::into_writer(&value, &mut old).expect("encode");
    let decoded: WeightsBody = ciborium::from_reader(old.as_slice()).expect("an old body decodes");
    assert_eq!(decoded.slip, SlipCostParams::default());
    assert_eq!(decoded.slip.window_s, 0.0, "off");
    check_weights(&decoded, &floor(1)).expect("an old body passes the checks");
    check_weights(&body, &floor(1)).expect("a well-formed slip term passes");

    for bad in [
        SlipCostParams {
            full: 0.2,
            ..body.slip
        },
        SlipCostParams {
            min_travel_m: 0.0,
            ..body.slip
        },
        SlipCostParams {
            window_s: -1.0,
            ..body.slip
        },
    ] {
        let b = WeightsBody {
            slip: bad,
            ..body.clone()
        };
        assert!(
            matches!(check_weights(&b, &floor(1)), Err(WeightsRejection::Malformed(_))),
            "{bad:?}"
        );
    }
    let nan = WeightsBody {
        slip: SlipCostParams {
            from: f32::NAN,
            ..body.slip
        },
        ..body.clone()
    };
    assert!(matches!(
        check_weights(&nan, &floor(1)),
        Err(WeightsRejection::NonFinite(_))
    ));
}

fn floor(floor: u64) -> WeightsPolicy<'static> {
    WeightsPolicy {
        floor,
        ..WeightsPolicy::offline()
    }
}

#[test]
fn weights_for_another_fleet_another_robot_or_past_their_expiry_are_refused() {
    let mut body = weights_body(3, 100);
    body.not_after_unix_ms = 2_000;
    body.target_robot = Some("r1".into());
    let policy = |fleet, robot, now| WeightsPolicy {
        fleet_id: Some(fleet),
        robot_id: Some(robot),
        floor: 0,
        now_unix_ms: Some(now),
    };
    check_weights(&body, &policy(EXAMPLE_FLEET, "r1", 1_999)).expect("in scope, in time");
    check_weights(&body, &policy(EXAMPLE_FLEET, "r1", 2_000)).expect("valid through not_after");
    assert_eq!(
        check_weights(&body, &policy("other", "r1", 1_000)),
        Err(WeightsRejection::WrongFleet {
            got: EXAMPLE_FLEET.into(),
            expected: "other".into()
        })
    );
    assert_eq!(
        check_weights(&body, &policy(EXAMPLE_FLEET, "r2", 1_000)).map_err(|e| e.label()),
        Err("wrong_target")
    );
    assert_eq!(
        check_weights(&body, &policy(EXAMPLE_FLEET, "r1", 2_001)).map_err(|e| e.label()),
        Err("expired")
    );
    // Fleet-wide weights reach every robot of the fleet; offline tools check none of it.
    body.target_robot = None;
    check_weights(&body, &policy(EXAMPLE_FLEET, "r2", 1_000)).expect("fleet-wide");
    check_weights(&body, &WeightsPolicy::offline()).expect("offline");
}

/// Fixed seed: the same 2 000 inputs on every run, so a failure reproduces and a pass means the same
/// thing each time (broader fuzzing: `terrapn-onboard bench-protocol --inputs N --seed S`).
fn fuzz_config() -> ProptestConfig {
    ProptestConfig {
        rng_seed: proptest::test_runner::RngSeed::Fixed(0x7E44_A9F1),
        failure_persistence: None,
        ..ProptestConfig::with_cases(2000)
    }
}

proptest! {
    #![proptest_config(fuzz_config())]

    #[test]
    fn arbitrary_bytes_never_panic(bytes in proptest::collection::vec(any::<u8>(), 0..2048)) {
        let _ = decode::<SampleBatch>(&bytes);
        let _ = decode::<SignedWeights>(&bytes);
        let _ = decode::<SampleAck>(&bytes);
        let _ = decode::<Telemetry>(&bytes);
        let _ = decode::<Heartbeat>(&bytes);
    }

    #[test]
    fn mutated_valid_payloads_never_panic(flips in proptest::collection::vec((any::<usize>(), any::<u8>()), 1..8), cut in any::<usize>()) {
        let mut bytes = batch_bytes();
        for (at, v) in flips {
            let i = HEADER_LEN + at % (bytes.len() - HEADER_LEN);
            bytes[i] = v;
        }
        let keep = HEADER_LEN + cut % (bytes.len() - HEADER_LEN + 1);
        let _ = decode::<SampleBatch>(&bytes[..keep]);
    }
}

#[test]
fn a_message_file_is_read_only_up_to_its_kinds_limit() {
    let max = wire::Kind::Weights.max_len();
    // An endless file: refused after max + 1 bytes, not read until memory runs out.
    let err = wire::read_message_file(std::path::Path::new("/dev/zero"), wire::Kind::Weights)
        .expect_err("/dev/zero is no weights file");
    assert_eq!(err.kind(), std::io::ErrorKind::InvalidData, "{err}");
    assert!(err.to_string().contains(&max.to_string()), "{err}");
    let dir = std::env::temp_dir().join(format!("terrapn-read-bounded-{}", std::process::id()));
    std::fs::create_dir_all(&dir).expect("dir");
    let path = dir.join("w.tpn");
    let file = std::fs::File::create(&path).expect("create");
    file.set_len(max as u64).expect("sparse file at the limit");
    assert_eq!(
        wire::read_message_file(&path, wire::Kind::Weights)
            .expect("at the limit")
            .len(),
        max
    );
    file.set_len(max as u64 + 1).expect("one byte more");
    assert!(wire::read_message_file(&path, wire::Kind::Weights).is_err());
    std::fs::remove_dir_all(&dir).ok();
}

#[test]
fn the_shipped_development_key_is_recognised_and_a_fresh_one_is_not() {
    let shipped = std::fs::read_to_string(concat!(
        env!("CARGO_MANIFEST_DIR"),
        "/../fixtures/dev-secrets/dev-trainer.key"
    ))
    .expect("dev key");
    let secret = shipped
        .lines()
        .find(|l| !l.starts_with('#') && !l.trim().is_empty())
        .expect("hex");
    let dev = WeightsSigner::from_hex(secret.trim()).expect("key");
    assert!(TrustedKeys::from_hex(&[dev.public_hex()])
        .expect("keys")
        .trusts_dev_key());
    let fresh = WeightsSigner::generate();
    assert!(!TrustedKeys::from_hex(&[fresh.public_hex()])
        .expect("keys")
        .trusts_dev_key());
}
