//! Print a rows.parquet (of `wrinkling sweep` or a cache entry `data/<key>/`) as a table, all
//! rows and columns unless `POLARS_FMT_MAX_ROWS` / `POLARS_FMT_MAX_COLS` say otherwise:
//! `cargo run --release --example rows -- FILE [column ...]` (or `just rows FILE ...`).
use std::path::Path;

fn main() -> Result<(), Box<dyn std::error::Error>> {
    let args: Vec<String> = std::env::args().skip(1).collect();
    let Some(file) = args.first() else {
        return Err("usage: rows FILE.parquet [column ...]".into());
    };
    for var in ["POLARS_FMT_MAX_ROWS", "POLARS_FMT_MAX_COLS"] {
        if std::env::var_os(var).is_none() {
            std::env::set_var(var, "-1");
        }
    }
    let table = wrinkling::io::parquet::read(Path::new(file))?;
    let frame = match &args[1..] {
        [] => table.frame,
        columns => table.frame.select(columns.iter().map(String::as_str))?,
    };
    println!("{frame}");
    Ok(())
}
