"""Pictures of DMGs and plans (matplotlib, written atomically)."""
