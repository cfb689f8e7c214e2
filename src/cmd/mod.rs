//! One module per subcommand; each has `Args` (clap) and `run`.

pub mod assets;
pub mod bench;
pub mod choices;
pub mod coco;
pub mod common;
pub mod eval;
pub mod experiment;
pub mod fit_interval;
pub mod generate;
pub mod merge;
pub mod predict;
pub mod prep;
pub mod render_view;
pub mod train;
pub mod verify;

/// Print an error with its whole cause chain, as `error: ...` then `  caused by: ...` lines.
/// A cause whose text the previous line already shows (an I/O error wrapped with its path) is
/// not repeated.
pub fn report_error(error: &anyhow::Error) {
    eprintln!("error: {error}");
    let mut previous = error.to_string();
    for cause in error.chain().skip(1) {
        let text = cause.to_string();
        if !previous.contains(&text) {
            eprintln!("  caused by: {text}");
        }
        previous = text;
    }
}
