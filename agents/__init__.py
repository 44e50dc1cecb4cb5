"""bjadwa agents: policies on top of the env — the planner expert, evaluation, RL training and
behaviour cloning."""
