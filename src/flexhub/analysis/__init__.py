"""Analysis on top of any model: frequency responses, modal models, state space, convergence."""
