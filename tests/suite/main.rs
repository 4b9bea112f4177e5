//! The kernel's integration tests, one module per file, built as one test binary: each binary of its own
//! instantiated and optimised the generic kernel (2D and 3D) anew, which was most of the release test build
//! (CI's minutes), and one binary also lets a long test run beside the short ones instead of alone.
//!
//! One file's tests: `cargo test --release --test suite FILE::` (e.g. `jsc_no_interlocking::`).

mod bad_input_refused;
mod ball_removal_keeps_history;
mod bond_breaks_at_strength;
mod bonded_contact_history;
mod c_abi_examples;
mod cantilever_tip_deflection;
mod checkpoint_restart;
mod common;
mod dashpots_stable_at_auto_dt;
mod density_scaling;
mod fast_first_step_is_caught;
mod fuzz_inputs;
mod header_is_current;
mod impact_restitution;
mod incline_sliding;
mod instruction_set_determinism;
mod joint_closure;
mod joint_input_refused;
mod jsc_no_interlocking;
mod lab_small_specimens;
mod lab_small_specimens_3d;
mod lattice_poisson_ratio;
mod msjcm_closure_law;
mod servo_holds_stress;
mod shaken;
mod stiff_contacts_stable;
mod thread_count_determinism;
mod vtk_output;
mod walled_box;
