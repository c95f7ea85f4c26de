"""D²CBRL-DQN."""
