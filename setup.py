"""Only the C stepping kernel; everything else is in pyproject.toml.

The extension is optional: without a C compiler the install still succeeds and the master runs
its Python loop (orchestrator/stepper.py says how the two relate).
"""

from setuptools import Extension, setup

setup(
    ext_modules=[
        Extension(
            "orchestrator.cosim._stepper",
            ["src/orchestrator/cosim/_stepper.c"],
            # no fused multiply-add: a connection's scale * value + offset rounds as Python's
            extra_compile_args=["-O2", "-ffp-contract=off"],
            optional=True,
        )
    ]
)
