"""Tensioning methods: scripted (no-tension, fixed, analytic) and learned (DRL, MDRL)."""
