//! Integration tests of stiction-sim, each against an independent truth (see each module).

mod budget;
mod cascade;
mod common;
mod convergence;
mod energy;
mod engine;
mod lugre;
mod stick;
mod validation;
mod zoh;
