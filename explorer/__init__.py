"""lunar-ascent front ends: CLI, viser explorer, trimesh rocket mesh, rerun streaming."""
