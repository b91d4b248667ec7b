"""shopvrb2: the SHOP-VRB2 and YCB-VRB benchmarks for closed-loop embodied reasoning in robot manipulation."""

from shopvrb2._runtime import configure_runtime

configure_runtime()

__version__ = "0.1.0"

__all__ = ["__version__", "load", "make_env"]


def __getattr__(name: str):
    # Heavy modules (pyarrow, pandas) load only when the API that needs them is used.
    if name == "load":
        from shopvrb2.io.dataset import load

        return load
    if name == "make_env":
        from shopvrb2.env import make_env

        return make_env
    raise AttributeError(f"module 'shopvrb2' has no attribute {name!r}")
