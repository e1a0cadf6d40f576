"""``python -m dmg_gym.cli``."""

from __future__ import annotations

from dmg_gym.cli import main

raise SystemExit(main())
