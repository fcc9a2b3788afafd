"""Studies the CLI runs: compare, cross-eval, validate-bp, phases, the stability study and
their figures. Library code: imported by the CLI and by the benchmark scripts."""
