//! Integration tests of stiction-sim, each against an independent truth (see each module).

mod alloc;
mod cascade;
mod common;
mod convergence;
mod design_loop;
mod energy;
mod engine;
mod lugre;
mod stick;
mod validation;
mod zoh;
