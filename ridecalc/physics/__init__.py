"""The car: element laws, aero surfaces, the named parameter records, the equations of motion, the drives."""
