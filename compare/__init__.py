"""crosswbc's harness: runs both controllers on the same MuJoCo scenarios, and the CLI."""
