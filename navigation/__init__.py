"""Navigation: OMPL planning (BIT* by default) on the inflated grid, path pruning, guidance, the
verbal overview."""
