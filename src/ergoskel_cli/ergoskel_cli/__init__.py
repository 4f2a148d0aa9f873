"""The ergoskel command: parses arguments and dispatches to the runtime, the trials, the lab tools and the safety proof."""
