"""Code generation: derived equations to reviewed Python and C source."""
