"""analysis: figures, tables and statistics from run directories. Reads files only; never the bus."""
