"""The truck: parameters, Pacejka tires, load transfer, the 3-DoF planning model (paper Eq. 14-25)
and the 14-DoF plant it drives, with its powertrain, brake, steering and driver."""
