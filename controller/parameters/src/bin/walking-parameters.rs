//! Prints what is generated from the parameter table: `toml` (the shipped `default.toml`) or
//! `markdown` (the table of every parameter).
use clap::{Parser, Subcommand};
use walking_parameters::{default_toml, markdown_table};

/// Prints what is generated from the walking controller's parameter table.
#[derive(Parser)]
#[command(version, about)]
struct Cli {
    #[command(subcommand)]
    what: What,
}

#[derive(Subcommand)]
enum What {
    /// The shipped controller/node/config/default.toml.
    Toml,
    /// The Markdown table of every parameter (name, unit, default, range, owner, description).
    Markdown,
}

fn main() {
    match Cli::parse().what {
        What::Toml => print!("{}", default_toml()),
        What::Markdown => print!("{}", markdown_table(&|_| true)),
    }
}
