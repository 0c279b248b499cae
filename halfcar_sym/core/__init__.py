"""The loaded model, its parameters, the error vocabulary and atomic output files."""
