"""Time domain: the delay-equation integrator and simulations."""
