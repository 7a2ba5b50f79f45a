"""Public datasets: 2-D landmark files (Victoria Park) through our association, and pose
graphs (INTEL, M3500) through the robust pose-graph solver."""
