//! `wrinkling cache`: the entries of a task cache with their labels, to find a task's files
//! ("the sweep of eta 47 seed 3") among directories named by hash.

use std::path::PathBuf;
use wrinkling::io::cache::{self, MODEL_VERSION};
use wrinkling::scene::task::Task;
use wrinkling::Error;

#[derive(clap::Args)]
pub struct CacheArgs {
    /// Task cache directory.
    #[arg(long, default_value = "data")]
    pub data: PathBuf,
    /// Only entries whose label has every one of these words (`eta 47 seed 3 3D`, `cg`,
    /// `Hessian`; `eta=47` counts as `eta 47`), case-insensitive.
    pub words: Vec<String>,
}

/// The words of a label or a query: split at blanks, `=` and `,`, lower case.
fn words(s: &str) -> Vec<String> {
    s.split(|c: char| c.is_whitespace() || c == '=' || c == ',')
        .filter(|w| !w.is_empty())
        .map(str::to_lowercase)
        .collect()
}

/// Prints `<dir>/<key>`, the task's label and its payload files, one entry per line (sorted by
/// label), and a count on stderr.
pub fn run(a: &CacheArgs) -> Result<(), Error> {
    if !a.data.is_dir() {
        return Err(Error::read(&a.data, "no such cache directory"));
    }
    let listed = cache::list(&a.data)?;
    let want: Vec<String> = a.words.iter().flat_map(|w| words(w)).collect();
    let mut lines = Vec::new();
    let mut other = 0;
    for e in &listed {
        let task = (e.model_version == MODEL_VERSION)
            .then(|| serde_json::from_value::<Task>(e.description["task"].clone()).ok())
            .flatten();
        let Some(task) = task else {
            other += 1;
            continue;
        };
        let label = task.label();
        let have = words(&label);
        if want.iter().all(|w| have.contains(w)) {
            let files: Vec<&str> = e.files.iter().map(|(n, _)| n.as_str()).collect();
            lines.push((label, e.key.clone(), files.join(" ")));
        }
    }
    lines.sort();
    for (label, key, files) in &lines {
        println!("{}\t{label}\t{files}", a.data.join(key).display());
    }
    eprintln!(
        "{} of {} entries of {MODEL_VERSION} in {}{}",
        lines.len(),
        listed.len() - other,
        a.data.display(),
        if other > 0 {
            format!(" ({other} of other model versions not listed)")
        } else {
            String::new()
        }
    );
    Ok(())
}
