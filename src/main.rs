//! The ascentmc command line (thin: the work is in the library).

use anyhow::Result;
use clap::{Parser, Subcommand};

#[derive(Parser)]
#[command(name = "ascentmc", version, about = "Monte Carlo dispersion engine for booster ascent guidance with pitch dynamics")]
struct Cli {
    #[command(subcommand)]
    command: Command,
}

#[derive(Subcommand)]
enum Command {
    /// Print the GPU adapter wgpu finds (or why none).
    Adapter,
}

fn main() -> Result<()> {
    let cli = Cli::parse();
    match cli.command {
        Command::Adapter => match ascentmc::gpu::GpuContext::new() {
            Ok(ctx) => println!("{}", ctx.adapter_line()),
            Err(e) => {
                eprintln!("{e}");
                std::process::exit(2);
            }
        },
    }
    Ok(())
}
