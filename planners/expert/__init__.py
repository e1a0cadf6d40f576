"""The DMG expert policy of YumiInHand-v0: plan, send one primitive per step, replan."""

from __future__ import annotations

from planners.expert.policy import DmgExpertPolicy

__all__ = ["DmgExpertPolicy"]
