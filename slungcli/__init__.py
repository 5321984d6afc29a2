"""slung: plan, simulate and analyse missions of a quadrotor carrying a slung load."""

__version__ = "0.1.0"
