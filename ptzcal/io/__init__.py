"""File formats: every read and write of ptzcal lives in this package."""
