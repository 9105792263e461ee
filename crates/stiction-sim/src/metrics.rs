//! Metrics of a recorded run (IAE, ISE, ITAE, step-response figures, stick-slip and friction figures).
