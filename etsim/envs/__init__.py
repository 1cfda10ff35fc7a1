"""Gymnasium environments: closed-loop event-camera visual odometry in MuJoCo scenes."""
