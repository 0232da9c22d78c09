"""Gait events, spatiotemporal parameters and preference statistics."""
