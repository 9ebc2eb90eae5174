"""Scripted demo sessions: declarative TOML files run through the Python client."""
