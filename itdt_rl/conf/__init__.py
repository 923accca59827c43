"""The Hydra configs of the apps (a package, so that they travel with a wheel)."""
