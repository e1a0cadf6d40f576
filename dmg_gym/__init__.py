"""MuJoCo Gymnasium environments of the dual-arm YuMi pushing and regrasping with the DMG."""

from __future__ import annotations

__version__ = "0.1.0"

__all__ = ["__version__"]
