"""Position controllers: SISO transfer-function factors, MIMO structures, discrete stepping."""
