"""Data shipped with dembpm: the study's averaged experimental SPT curves (CSV)."""
