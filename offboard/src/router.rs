//! A site's Zenoh router, the way rmw_zenoh deploys one per host or per site: robots and the trainer
//! are its clients and meet there, and the fleet's access-control policy is enforced there (it sees
//! every transport). `provision --router` writes its session file (`DIR/router/zenoh/router.json5`:
//! mutual TLS with the fleet's CA, the policy) and makes the trainer a client of it.

use std::path::Path;
use std::time::Duration;

/// Run the router until `stop` turns true.
pub async fn run(
    session_file: &Path,
    listen: Option<&str>,
    mut stop: tokio::sync::watch::Receiver<bool>,
) -> anyhow::Result<()> {
    let config = crate::zenoh_config(session_file, "listen/endpoints", listen)?;
    let mode = config.get_json("mode").unwrap_or_default();
    if mode.trim_matches('"') != "router" {
        anyhow::bail!(
            "{}: mode is {mode}, a router's session must be `router`",
            session_file.display()
        );
    }
    let session = zenoh::open(config)
        .await
        .map_err(|e| anyhow::anyhow!("opening the Zenoh router: {e}"))?;
    let locators = session.info().locators().await;
    tracing::info!(
        "router listening on {:?}",
        locators.iter().map(|l| l.to_string()).collect::<Vec<_>>()
    );
    while !*stop.borrow() {
        if stop.changed().await.is_err() {
            break;
        }
    }
    tracing::info!("router stopping");
    let _ = tokio::time::timeout(Duration::from_secs(3), session.close()).await;
    Ok(())
}
