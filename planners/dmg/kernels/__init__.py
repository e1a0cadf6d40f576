"""Compiled (numba) kernels of the DMG build: sampling, segmentation, finger test, graph."""
