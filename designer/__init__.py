"""bottomfollow designer: model, regulator equations, gains, stability, CLI."""
