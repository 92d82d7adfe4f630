import os

# Tests run on CPU with small sizes; keep XLA from grabbing all cores' worth of threads.
os.environ.setdefault("JAX_PLATFORMS", "cpu")
