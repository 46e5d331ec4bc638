"""What a run is asked to do: the run file (schema and reader), its input tables, the size check of
the recording it asks for."""
