//! Benchmark crate: the benchmarks live in `benches/`; this library is empty.
