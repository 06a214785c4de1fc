"""The water the fleet moves in: ocean current fields (pure code; a gridded one reads its file at load)."""
