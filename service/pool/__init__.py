"""The worker pool: supervised worker processes (or Ray actors) fed from a fair queue."""
