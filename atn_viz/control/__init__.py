"""Reference profile, tilt setpoint, feedback linearization and gains."""
