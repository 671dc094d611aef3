"""What road and what traffic: scenario ids mapped to factories with frozen configs."""
