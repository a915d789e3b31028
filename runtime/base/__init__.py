"""Base pieces shared by the derivation and the runtime: errors, paths, angles, C names,
atomic output folders, banners and the Jinja2 environment. Imports no other project module."""
