"""Float64 guard for the library's entry points.

The library never changes global JAX settings on import; the CLI, the tests and the
notebooks turn on ``jax_enable_x64``. Entry points call :func:`require_x64` so that a
program running in float32 fails with a message that says how to fix it.
"""

import jax
import jax.numpy as jnp


def require_x64() -> None:
    """Raise ``RuntimeError`` unless JAX runs in float64 mode (``jax_enable_x64``: float64
    is then its own canonical dtype, not float32)."""
    if jax.dtypes.canonicalize_dtype(jnp.float64) != jnp.float64:
        raise RuntimeError(
            "vivjax needs float64: call jax.config.update('jax_enable_x64', True) before "
            "building a model (or set the environment variable JAX_ENABLE_X64=1)."
        )
