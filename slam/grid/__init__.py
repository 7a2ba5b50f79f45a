"""The occupancy grid: depth frames → Open3D clouds → a log-odds floor grid (``GridMap``)."""
