"""Model B, the two-body Coulomb law of static friction (paper, section 3): both bodies glued
into one sparse factorisation and condensed onto the interface jump (:mod:`.interface`), the
Newton method on the slips (:mod:`.step`), the starts of Newton (:mod:`.newton_path`: the
bonded start, the other law's solution, the Tresca fixed point of :mod:`.tresca`, the
ε-continuation of :mod:`.continuation`), the Result (:mod:`.result`) and the solve with its
failure diagnosis (:mod:`.solver`).

Layer: part of :mod:`shellfriction.models`.
"""
