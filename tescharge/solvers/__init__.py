"""Solvers of the day-ahead problem (Ipopt, bisection, closed form, SCA) and their one Result type."""
