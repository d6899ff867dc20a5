"""s-bot self-assembly arenas (docs/self-assembly.md)."""
