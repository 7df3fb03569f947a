"""Library code behind the experiments: season runner, closed loop, sweeps, benchmarks."""
