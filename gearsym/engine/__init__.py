"""The generic periodic-orbit engine. It sees only compiled systems; it never imports sympy."""
