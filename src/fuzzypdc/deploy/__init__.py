"""Deploying a certified controller: controller cards, generated C (issue 17)."""
