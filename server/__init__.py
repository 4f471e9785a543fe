"""The study's play server: lockstep games over websockets, logged to SQL."""
