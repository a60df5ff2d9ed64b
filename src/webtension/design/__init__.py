"""Design tools: dancer loading, passive and active dancer sizing, sweeps."""
