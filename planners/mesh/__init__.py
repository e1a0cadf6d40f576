"""Object meshes: loading and cleaning, simplification, built-in and own procedural objects."""
