//! The explorer page end to end in headless Chromium (`tests/browser/explorer.mjs`, driven by
//! the npm package playwright-core): the first full frame, two wheel zooms, the URL, a canvas
//! that is not blank, the centre shown equal to the server's, no page error, a screenshot in
//! `target/explorer.png`. `.ci/run` installs Chromium and the package; without them the test
//! says what is missing and passes.

mod common;

use std::path::Path;
use std::process::Command;

#[test]
fn the_explorer_renders_zooms_and_keeps_its_state_in_the_url() {
    let root = Path::new(env!("CARGO_MANIFEST_DIR")).join("../..");
    let script = root.join("tests/browser/explorer.mjs");
    let chromium = std::env::var("CHROMIUM").unwrap_or_else(|_| "/usr/bin/chromium".into());
    let missing = if !Path::new(&chromium).exists() {
        Some(format!(
            "no Chromium at {chromium} (apt-get install chromium)"
        ))
    } else if Command::new("node").arg("--version").output().is_err() {
        Some("no node on PATH".to_string())
    } else if !root
        .join("tests/browser/node_modules/playwright-core")
        .exists()
    {
        Some("playwright-core is not installed (npm ci --prefix tests/browser)".to_string())
    } else {
        None
    };
    if let Some(why) = missing {
        eprintln!("skipped: {why}");
        return;
    }
    let server = common::Server::start(&[]);
    let url = server.url();
    let shot = root.join("target/explorer.png");
    let out = Command::new("node")
        .arg(&script)
        .arg(&url)
        .arg(&shot)
        .env("CHROMIUM", &chromium)
        .output()
        .unwrap();
    drop(server);
    assert!(
        out.status.success(),
        "{}{}",
        String::from_utf8_lossy(&out.stdout),
        String::from_utf8_lossy(&out.stderr)
    );
    println!("{}", String::from_utf8_lossy(&out.stdout));
    assert!(shot.exists());
}
