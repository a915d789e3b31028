"""Base pieces shared by the derivation and the runtime: errors, paths, angles, C names,
output folders the tool owns (manifest, atomic swap, lock), banners and the Jinja2
environment. Imports no other project module."""
