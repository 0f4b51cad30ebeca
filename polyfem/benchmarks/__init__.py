"""Reproduction harnesses (the course's reference tables). Used by ``scripts/`` and the
tests; no other part of polyfem imports this package."""
