//! Protocol benchmark: encode/decode time per sample, and at least a million hostile inputs through
//! the decoders (random bytes, and valid payloads with flipped bytes and cuts), none of which may panic.

use super::median;
use crate::cli::BenchProtocolArgs;
use rand::{Rng, SeedableRng};
use std::collections::BTreeMap;
use std::time::Instant;
use terrapn_protocol::examples::{sample_batch, weights_body};
use terrapn_protocol::{decode, encode, SampleAck, SampleBatch, SignedWeights, Telemetry, WeightsSigner};

pub fn run(args: BenchProtocolArgs) -> anyhow::Result<()> {
    let one = sample_batch("husky1", 1, 1, 50);
    let bytes = encode(&one)?;
    let (mut enc_us, mut dec_us) = time_codec(&one, &bytes)?;
    let seeds = fuzz_seeds()?;
    let mut rng = rand::rngs::StdRng::seed_from_u64(args.seed);
    let mut outcomes: BTreeMap<&'static str, u64> = BTreeMap::new();
    let mut panics = 0u64;
    let t = Instant::now();
    let mut buf = Vec::new();
    for i in 0..args.inputs {
        hostile_input(&mut buf, i, &seeds, &mut rng);
        match decode_every_message(&buf) {
            Ok((a, b)) => {
                *outcomes.entry(a).or_default() += 1;
                *outcomes.entry(b).or_default() += 1;
            }
            Err(_) => panics += 1,
        }
    }
    let fuzz_s = t.elapsed().as_secs_f64();
    let report = serde_json::json!({
        "sample_bytes": bytes.len(),
        "encode_us_median": (median(&mut enc_us) * 100.0).round() / 100.0,
        "decode_us_median": (median(&mut dec_us) * 100.0).round() / 100.0,
        "fuzz_inputs": args.inputs,
        "fuzz_panics": panics,
        "fuzz_seconds": (fuzz_s * 100.0).round() / 100.0,
        "fuzz_outcomes": outcomes,
    });
    if args.json {
        println!("{report}");
    } else {
        println!("{}", serde_json::to_string_pretty(&report)?);
    }
    if panics > 0 {
        anyhow::bail!("{panics} inputs made a decoder panic");
    }
    Ok(())
}

/// Encode and decode times of one sample batch (µs), one per round of 400: the median of rounds
/// is steadier than one long loop on a shared machine.
fn time_codec(one: &SampleBatch, bytes: &[u8]) -> anyhow::Result<(Vec<f64>, Vec<f64>)> {
    let rounds = 25;
    let per_round = 400;
    let (mut enc_us, mut dec_us) = (Vec::new(), Vec::new());
    for _ in 0..rounds {
        let t = Instant::now();
        for _ in 0..per_round {
            std::hint::black_box(encode(std::hint::black_box(one))?);
        }
        enc_us.push(t.elapsed().as_secs_f64() * 1e6 / per_round as f64);
        let t = Instant::now();
        for _ in 0..per_round {
            std::hint::black_box(
                decode::<SampleBatch>(std::hint::black_box(bytes)).map_err(|e| anyhow::anyhow!("{e}"))?,
            );
        }
        dec_us.push(t.elapsed().as_secs_f64() * 1e6 / per_round as f64);
    }
    Ok((enc_us, dec_us))
}

/// Valid payloads of each kind the robot and trainer exchange, for the fuzzer to damage: flipped
/// bytes in a valid message reach deeper into a decoder than random bytes do.
fn fuzz_seeds() -> anyhow::Result<[Vec<u8>; 3]> {
    Ok([
        encode(&sample_batch("husky1", 1, 4, 50))?,
        encode(
            &WeightsSigner::generate()
                .sign(&weights_body(3, 2000))
                .map_err(|e| anyhow::anyhow!(e))?,
        )?,
        encode(&SampleAck {
            robot_id: "husky1".into(),
            epoch: 7,
            contiguous_seq: 9,
        })?,
    ])
}

/// Input `i` into `buf`: every fourth random bytes, the others a seed with 1–5 bytes flipped and
/// sometimes cut short.
fn hostile_input(buf: &mut Vec<u8>, i: u64, seeds: &[Vec<u8>], rng: &mut rand::rngs::StdRng) {
    buf.clear();
    if i.is_multiple_of(4) {
        let len = rng.gen_range(0..512);
        buf.extend((0..len).map(|_| rng.gen::<u8>()));
    } else {
        let seed = &seeds[i as usize % seeds.len()];
        buf.extend_from_slice(seed);
        for _ in 0..rng.gen_range(1..6) {
            let at = rng.gen_range(0..buf.len());
            buf[at] = rng.gen();
        }
        if rng.gen_bool(0.3) {
            buf.truncate(rng.gen_range(0..buf.len()));
        }
    }
}

/// `buf` through every decoder, a panic caught rather than ending the run; the outcome labels of
/// the sample-batch and weights decoders (the two whose errors the link reports).
fn decode_every_message(buf: &[u8]) -> std::thread::Result<(&'static str, &'static str)> {
    std::panic::catch_unwind(|| {
        let label = |r: Result<(), terrapn_protocol::DecodeError>| r.err().map_or("ok", |e| e.label());
        let a = label(decode::<SampleBatch>(buf).map(|_| ()));
        let b = label(decode::<SignedWeights>(buf).map(|_| ()));
        let _ = decode::<SampleAck>(buf);
        let _ = decode::<Telemetry>(buf);
        (a, b)
    })
}
