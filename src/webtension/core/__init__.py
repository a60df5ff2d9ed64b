"""The shared core: what every layer of webtension uses, and nothing that uses a layer above.

=====================================  =========================================================
module                                 holds
=====================================  =========================================================
:mod:`webtension.core.types`           the array aliases (``FloatArray`` is defined here once)
:mod:`webtension.core.contract`        the controller contract: signal indices, status flags,
                                       the kernel type, the ``Controller`` protocol, the one
                                       coercion of a controller to its kernel
:mod:`webtension.core.discretize`      the one exact (balanced) zero-order-hold discretization
:mod:`webtension.core.interrupts`      a received SIGINT/SIGTERM as a state: checked before any
                                       output is committed and in every wait for a worker
=====================================  =========================================================

Errors (:mod:`webtension.errors`), units (:mod:`webtension.units`) and the optional compiler
(:mod:`webtension._jit`) belong to this layer too; they keep their public import paths, which
users and tracebacks already name (``webtension.errors.ParameterError``). The layer stack is
declared in ``docs/architecture.md`` and enforced by ``tests/test_architecture.py``.
"""
