"""Solvers: sparse factorisation (with reuse), the exact friction QP, damped Newton."""
