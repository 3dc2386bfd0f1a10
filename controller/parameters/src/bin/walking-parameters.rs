//! Prints what is generated from the parameter table: `toml` (the shipped `default.toml`) or
//! `markdown` (the table of every parameter).
use walking_parameters::{default_toml, markdown_table};

fn main() -> anyhow::Result<()> {
    match std::env::args().nth(1).as_deref() {
        Some("toml") => print!("{}", default_toml()),
        Some("markdown") => print!("{}", markdown_table(&|_| true)),
        _ => anyhow::bail!("usage: walking-parameters toml|markdown"),
    }
    Ok(())
}
