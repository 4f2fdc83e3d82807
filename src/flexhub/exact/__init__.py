"""The exact solution: closed-form transfer functions, exact modes, and the paper's GSS."""
