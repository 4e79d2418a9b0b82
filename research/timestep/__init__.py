"""The time step: the model's convergence study and the time step at the level of the limit."""
