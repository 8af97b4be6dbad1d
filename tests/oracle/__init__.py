"""The independent plain-numpy oracle of the tests (never imports nlhinf)."""
