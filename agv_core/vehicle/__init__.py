"""The truck as the planner sees it: parameters, Pacejka tires, load transfer, the acceleration
envelope and the 3-DoF planning model (paper Eq. 14-25). The 14-DoF plant that plays the real
truck is ``agv_core.plant``; nothing here imports it."""
