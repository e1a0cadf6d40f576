"""DMG generation (paper section V-A): mesh sampling, contact areas, finger angles, the graph."""
