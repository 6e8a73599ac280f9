//! The benchmarks of capsule-lbm are the bench targets of this package (`cargo bench -p
//! capsule-lbm-benches --bench lbm_step | membrane | coupling`); the library is empty.
