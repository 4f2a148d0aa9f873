"""The safety proof: faults injected into every lift bag, and the supervisor's guarantees checked on every sample."""
