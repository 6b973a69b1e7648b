"""The discrete problem and its solvers: the balance and its time loop (static,
Newmark, mixed, finite strain, updated mesh), contact and obstacles, loads, linear and
Newton solvers, adaptive stepping, and the measures observed on a simulation."""
