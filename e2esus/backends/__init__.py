"""Numeric backends: the numpy reference and the CasADi evaluators."""
