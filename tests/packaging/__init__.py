"""Tests of the bundle configuration (packaging/)."""
