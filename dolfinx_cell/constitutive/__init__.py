"""The constitutive model: kinematics, the hyperelastic and generalized-Maxwell laws,
their internal variables (history) and the parameter fields of space and time."""
