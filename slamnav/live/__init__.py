"""Live runs: MAVLink (pymavlink) and growing-file sources, the replay tool, the streaming
EKF runner and its outputs (docs/live.md)."""
