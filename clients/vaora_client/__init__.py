"""vaora-client: a thin HTTP client for vaora-service."""
