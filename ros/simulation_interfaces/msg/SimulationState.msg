# The state of the simulation.

uint8 STATE_STOPPED = 0        # Paused and reset.
uint8 STATE_PLAYING = 1        # Running.
uint8 STATE_PAUSED = 2         # Holding state and time; no steps taken.
uint8 STATE_QUITTING = 3       # Closing.
uint8 STATE_NO_WORLD = 4       # No world loaded.
uint8 STATE_LOADING_WORLD = 5  # A world is being loaded.

uint8 state
