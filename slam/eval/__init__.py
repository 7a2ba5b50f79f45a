"""Evaluation against ground truth: trajectories (evo), association, landmark errors, grid
accuracy. Ground truth joins the estimate here, by observation id: the backend never holds
it."""
