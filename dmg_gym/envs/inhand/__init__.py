"""YumiInHand-v0: one DMG primitive per step, with its executor, queries and handover."""
