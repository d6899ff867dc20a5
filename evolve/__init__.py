"""Evolution CLI and API."""
