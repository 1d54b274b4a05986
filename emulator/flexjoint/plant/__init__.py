"""The physical side: the arm (eq. (1)), its sensors and actuator, the power stage's timing, faults."""
