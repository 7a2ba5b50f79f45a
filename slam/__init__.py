"""The estimator, in four parts: the landmark factor graph of cane poses and objects
(``slam.landmarks``), the occupancy grid from depth (``slam.grid``), RGB-D odometry for a
camera without a tracking module (``slam.odometry``), and, apart from what runs on the cane,
evaluation against ground truth (``slam.eval``) and public datasets (``slam.datasets``)."""
