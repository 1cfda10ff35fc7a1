"""Visual odometry from tracked 3D features: robust rigid alignment, pose integration, drift metrics."""
