"""Planning: time parameterisation, trajectories, task plans (free-space planning comes later)."""
