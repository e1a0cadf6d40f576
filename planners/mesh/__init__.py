"""Object meshes: loading and cleaning mesh files, simplification, the built-in objects."""
