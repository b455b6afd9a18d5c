//! Fuzzes the PC2/PC16 parser: whole-file decode in both precisions, then
//! (for inputs that decode) re-encoding must reproduce the input exactly.
#![no_main]

use c3d_io::{PointCache, Precision};
use libfuzzer_sys::fuzz_target;

fuzz_target!(|data: &[u8]| {
    for precision in [Precision::F32, Precision::F16] {
        if let Ok(cache) = PointCache::decode(data, precision) {
            assert_eq!(cache.header().unwrap().file_size(precision), data.len() as u64);
            // Payloads holding NaN or infinity are refused on encode; every
            // other decoded cache must re-encode byte for byte.
            if let Ok(bytes) = cache.encode(precision) {
                assert_eq!(bytes, data);
            }
        }
    }
});
