"""The dispatcher's domain: lifecycles (states and their transition tables) and errors."""
