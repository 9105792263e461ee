//! The validated `Scenario`: a drive, a friction model, a test (reference, load) and the structures to compare.
