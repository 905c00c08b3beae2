"""Linear analysis: the plant linearised at rest, the sampled PID-type loop on it, its margins."""
