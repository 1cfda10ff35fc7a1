"""Events: the v2e-style pixel model, DSEC-style event files and the learning representations."""
