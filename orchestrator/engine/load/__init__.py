"""From files to live FMU instances: SSP system structures and archives, FMU instances (the FMI call
layer), unit conversions of connections, the checked system."""
