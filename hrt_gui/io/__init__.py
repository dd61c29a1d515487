"""File input and output: records, drives, models and projects (no Qt here)."""
