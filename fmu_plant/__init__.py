"""The rigid two-link arm of Yang et al. (2022), Section 4, as dynamics and as an FMU."""
