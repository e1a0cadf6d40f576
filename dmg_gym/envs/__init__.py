"""Gymnasium environments of the dual-arm YuMi: in-hand pushing and DMG primitives."""
