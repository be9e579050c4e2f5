"""vinkit."""
