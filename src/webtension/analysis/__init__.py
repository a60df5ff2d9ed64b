"""Frequency-domain analysis: attenuation ratio, constraint checks, closed loops, spectra."""
