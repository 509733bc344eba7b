"""slamnav's shipped data: the simulator's scenarios (``*.toml``) and example real logs
(``real/``). Installed as the package ``slamnav.datasets``; found through :mod:`slamnav.resources`."""
