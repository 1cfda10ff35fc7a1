"""Pictures for people: contact sheets, track and trajectory plots (OpenCV), rerun recordings."""
