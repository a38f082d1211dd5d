"""Independent NumPy forms of the compiled kernels, kept as test oracles.

The package computes everything with its compiled kernels (:mod:`apf_mj.nav.jit`); these are
the same algorithms written another way, array at a time, so that a test can tie a kernel to
a second implementation on random cases. Nothing in ``apf_mj`` imports them.
"""
