"""Problems as pure JAX reward functions: numerical studies, vehicle tracking, Brax."""
