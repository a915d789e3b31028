"""Scenarios as data: the team, its leader, its controller and the conditions of a run
(the disturbances of eq. 30-31 and the imperfections beyond §3), read from TOML."""
