"""Reading recordings back: signals, events and information of an MCAP file, and the recovery of
an unfinished one."""
