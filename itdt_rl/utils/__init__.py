"""Small shared helpers (config validation, performance settings)."""
