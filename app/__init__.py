"""Structural dynamics of machines modelled as rigid bodies on spring-dampers."""

from app.blas import set_environment

# before anything imports numpy: its BLAS starts with ANALYSIS_BLAS_THREADS threads (1)
set_environment()
