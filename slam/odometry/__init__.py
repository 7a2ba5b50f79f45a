"""Odometry from the camera itself (Open3D RGB-D odometry), for a cane without a tracker."""
