"""Structural dynamics of machines modelled as rigid bodies on spring-dampers."""
