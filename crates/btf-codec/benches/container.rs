//! Criterion benchmark of the container checksum (CRC-32 over every stream written and
//! read): slicing by 8 against the bytewise table loop it replaced, on 64 MiB (one f16 view
//! block of a paper-scale raw stream is 2 MiB; the whole stream 2.4 GiB).

use btf_codec::stream::crc32;
use criterion::{Criterion, Throughput, criterion_main};
use std::hint::black_box;
use std::time::Duration;

/// The bytewise table CRC-32 (one dependent lookup per byte): the alternative.
fn crc32_bytewise(bytes: &[u8]) -> u32 {
    let mut table = [0u32; 256];
    for (i, e) in table.iter_mut().enumerate() {
        let mut c = i as u32;
        for _ in 0..8 {
            c = if c & 1 != 0 {
                0xEDB8_8320 ^ (c >> 1)
            } else {
                c >> 1
            };
        }
        *e = c;
    }
    let mut c = 0xFFFF_FFFFu32;
    for &b in bytes {
        c = table[((c ^ u32::from(b)) & 0xFF) as usize] ^ (c >> 8);
    }
    c ^ 0xFFFF_FFFF
}

fn checksum(c: &mut Criterion) {
    let mut x = 0x2545_F491u32;
    let data: Vec<u8> = (0..64 << 20)
        .map(|_| {
            x ^= x << 13;
            x ^= x >> 17;
            x ^= x << 5;
            x as u8
        })
        .collect();
    assert_eq!(crc32(&data), crc32_bytewise(&data));
    let mut g = c.benchmark_group("container-crc32");
    g.throughput(Throughput::Bytes(data.len() as u64))
        .sample_size(10)
        .warm_up_time(Duration::from_millis(300))
        .measurement_time(Duration::from_secs(3));
    g.bench_function("slicing by 8, 64 MiB", |b| {
        b.iter(|| black_box(crc32(&data)))
    });
    g.bench_function("bytewise table, 64 MiB", |b| {
        b.iter(|| black_box(crc32_bytewise(&data)))
    });
    g.finish();
}

fn benches() {
    let mut c = Criterion::default().configure_from_args();
    checksum(&mut c);
}

criterion_main!(benches);
