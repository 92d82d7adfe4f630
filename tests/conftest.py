import os

import pytest

# Tests run on CPU with small sizes; keep XLA from grabbing all cores' worth of threads.
os.environ.setdefault("JAX_PLATFORMS", "cpu")


@pytest.fixture(scope="module")
def small_suite(request):
    """``small_suite(name, **changed)``: ``get_suite(name)`` at the test module's small
    sizes (its ``SMALL`` dict of :func:`irljax.suites.get_suite` arguments), with
    ``changed`` replacing some of them."""
    from irljax.suites import get_suite

    sizes = getattr(request.module, "SMALL", None)
    if not isinstance(sizes, dict):
        raise TypeError(f"{request.module.__name__} defines no SMALL dict for small_suite")

    def build(name: str, **changed):
        return get_suite(name, **{**sizes, **changed})

    return build
