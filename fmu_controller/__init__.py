"""The ANSFTSMC controller of Yang et al. (2022) and the paper's reference trajectory, as laws and FMUs."""
