//! The shortest bond, as a fraction of its rest length, in the end state of every sweep in the
//! cache (`data/`): how the README's "Collapsed bonds" figures were measured.
//! `cargo run --release --example bond_ratio [DIR]` prints one line per entry.
use wrinkling::model::Model;
use wrinkling::network::NetworkSpec;
use wrinkling::scene::output::{decode_state, STATE_FILE};

fn main() -> Result<(), Box<dyn std::error::Error>> {
    let root = std::env::args().nth(1).unwrap_or_else(|| "data".into());
    for entry in std::fs::read_dir(&root)? {
        let dir = entry?.path();
        let (Ok(manifest), Ok(state)) = (
            std::fs::read_to_string(dir.join("MANIFEST.json")),
            std::fs::read(dir.join(STATE_FILE)),
        ) else {
            continue;
        };
        let m: serde_json::Value = serde_json::from_str(&manifest)?;
        let net = &m["task"]["task"]["sweep"]["network"];
        let spec: NetworkSpec = serde_json::from_value(net.clone())?;
        let end = decode_state(&state)?;
        let mut model = Model::new(&spec.build()?, end.material, end.dims);
        model.gamma = end.gamma;
        println!(
            "{:.3e} {} {} {:?} gamma {:.3} {}",
            model.min_length_ratio(&end.x),
            m["model_version"],
            spec.label(),
            end.dims,
            end.gamma,
            dir.display()
        );
    }
    Ok(())
}
