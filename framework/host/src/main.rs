//! `humotion`: plan human-like motion from a TOML configuration with a planner plugin.
//!
//! This file only parses arguments and dispatches; each command lives in [`cli`].
// The clap doc comments are CLI help text, where `[planner]` means a TOML section.
#![allow(rustdoc::broken_intra_doc_links)]

use std::process::ExitCode;

use clap::{Parser, Subcommand};

mod cli;

#[derive(Parser)]
#[command(
    name = "humotion",
    version,
    about = "Human-like motion for robot arms and avatars, from functional principal components of human hand motion.",
    long_about = "Human-like motion for robot arms and avatars.\n\nA TOML configuration names a planner plugin ([planner] plugin = \"fpc\") and a task (start, goal, duration, rate, obstacles); humotion loads the plugin from its dynamic library, plans, and writes the trajectory (SI units: metres, radians, seconds).\n\nPlugins are found by name next to this executable or in the directories of HUMOTION_PLUGIN_PATH; a value containing '/' is a path.\n\nExit status: 0 success, 1 no acceptable result (no trajectory found, a plan the host found unsafe, a simulated arm that missed, left its limits or collided), 2 invalid input (file, line and field named; out-of-range numbers, over the memory budget), 3 plugin or transport failure, 4 timed out waiting for a trajectory (listen, sim --subscribe)."
)]
struct Cli {
    #[command(subcommand)]
    command: Command,
    /// Most memory a command may plan to use (e.g. 512MiB, 8GiB): requests whose estimate
    /// is larger are refused with exit 2 before anything is allocated.
    #[arg(long, global = true, env = "HUMOTION_MEMORY_BUDGET", default_value = "2GiB", value_parser = humotion_host::budget::MemoryBudget::parse)]
    memory_budget: humotion_host::budget::MemoryBudget,
}

#[derive(Subcommand)]
enum Command {
    Plan(cli::plan::Args),
    Replan(cli::replan::Args),
    Obstacles(cli::obstacles::ObstaclesArgs),
    Listen(cli::listen::Args),
    Batch(cli::batch::Args),
    Sim(cli::sim::Args),
    Fpca(cli::basis::FpcaArgs),
    Scenes(cli::scenes::Args),
    SynthReaches(cli::basis::SynthReachesArgs),
    CheckPlugin(cli::check_plugin::Args),
    Eval(cli::eval::Args),
    BenchOnline(cli::bench_online::Args),
}

fn main() -> ExitCode {
    let arguments = Cli::parse();
    cli::set_budget(arguments.memory_budget);
    let result = match arguments.command {
        Command::Plan(args) => cli::plan::run(&args),
        Command::Replan(args) => cli::replan::run(&args),
        Command::Obstacles(args) => cli::obstacles::run(&args),
        Command::Listen(args) => cli::listen::run(&args),
        Command::Batch(args) => cli::batch::run(&args),
        Command::Sim(args) => cli::sim::run(&args),
        Command::Fpca(args) => cli::basis::fpca(&args),
        Command::Scenes(args) => cli::scenes::run(&args),
        Command::SynthReaches(args) => cli::basis::synth_reaches(&args),
        Command::CheckPlugin(args) => cli::check_plugin::run(&args),
        Command::Eval(args) => cli::eval::run(&args),
        Command::BenchOnline(args) => cli::bench_online::run(&args),
    };
    match result {
        Ok(()) => ExitCode::SUCCESS,
        Err(failure) => {
            if !failure.message.is_empty() {
                eprintln!("humotion: {}", failure.message);
            }
            ExitCode::from(failure.status)
        }
    }
}
