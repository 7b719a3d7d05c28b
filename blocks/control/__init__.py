"""Closing the loop: the pointing controller and the closed-loop evaluation."""
