//! An in-test TCP proxy that injects latency, limits bandwidth and cuts the link.
//!
//! `tc netem` is not available on these machines, so faults are injected here: each direction of each
//! connection is a pump that timestamps chunks as they arrive and releases them `latency` later, paced
//! to `bandwidth`. A cut closes every open connection and refuses new ones until it is lifted.

use std::net::SocketAddr;
use std::sync::atomic::{AtomicBool, AtomicU64, Ordering};
use std::sync::Arc;
use std::time::{Duration, Instant};
use tokio::io::{AsyncReadExt, AsyncWriteExt};
use tokio::net::{TcpListener, TcpStream};

#[derive(Default)]
pub struct Faults {
    /// One-way delay added to every chunk (ms).
    pub latency_ms: AtomicU64,
    /// Bytes per second per direction (0: unlimited).
    pub bandwidth: AtomicU64,
    /// While true, connections are closed and refused.
    pub cut: AtomicBool,
    /// Bumped by every cut, so pumps notice it even if it is lifted quickly.
    generation: AtomicU64,
}

pub struct Proxy {
    pub addr: SocketAddr,
    pub faults: Arc<Faults>,
    runtime: Option<tokio::runtime::Runtime>,
}

impl Proxy {
    /// Listen on 127.0.0.1 (a free port) and forward to `target`.
    pub fn start(target: SocketAddr) -> std::io::Result<Proxy> {
        let runtime = tokio::runtime::Builder::new_multi_thread()
            .worker_threads(1)
            .enable_all()
            .build()?;
        let listener = runtime.block_on(TcpListener::bind("127.0.0.1:0"))?;
        let addr = listener.local_addr()?;
        let faults = Arc::new(Faults::default());
        let f = faults.clone();
        runtime.spawn(async move {
            while let Ok((client, _)) = listener.accept().await {
                if f.cut.load(Ordering::SeqCst) {
                    drop(client);
                    continue;
                }
                let f = f.clone();
                tokio::spawn(async move {
                    if let Ok(server) = TcpStream::connect(target).await {
                        let _ = client.set_nodelay(true);
                        let _ = server.set_nodelay(true);
                        let generation = f.generation.load(Ordering::SeqCst);
                        let (cr, cw) = client.into_split();
                        let (sr, sw) = server.into_split();
                        let a = tokio::spawn(pump(cr, sw, f.clone(), generation));
                        let b = tokio::spawn(pump(sr, cw, f, generation));
                        let _ = tokio::join!(a, b);
                    }
                });
            }
        });
        Ok(Proxy {
            addr,
            faults,
            runtime: Some(runtime),
        })
    }

    pub fn endpoint(&self) -> String {
        format!("tcp/{}", self.addr)
    }

    /// The proxy as a TLS endpoint under the name a provisioned trainer's certificate carries:
    /// TLS runs end to end through it.
    pub fn tls_endpoint(&self) -> String {
        format!("tls/127.0.0.1:{}", self.addr.port())
    }

    pub fn set_latency(&self, ms: u64) {
        self.faults.latency_ms.store(ms, Ordering::SeqCst);
    }

    pub fn set_bandwidth(&self, bytes_per_second: u64) {
        self.faults.bandwidth.store(bytes_per_second, Ordering::SeqCst);
    }

    /// Close all connections and refuse new ones, until [`Proxy::restore`].
    pub fn cut(&self) {
        self.faults.cut.store(true, Ordering::SeqCst);
        self.faults.generation.fetch_add(1, Ordering::SeqCst);
    }

    pub fn restore(&self) {
        self.faults.cut.store(false, Ordering::SeqCst);
    }
}

impl Drop for Proxy {
    fn drop(&mut self) {
        if let Some(rt) = self.runtime.take() {
            rt.shutdown_timeout(Duration::from_secs(1));
        }
    }
}

async fn pump(
    mut from: tokio::net::tcp::OwnedReadHalf,
    mut to: tokio::net::tcp::OwnedWriteHalf,
    f: Arc<Faults>,
    generation: u64,
) {
    let (tx, mut rx) = tokio::sync::mpsc::channel::<(Instant, Vec<u8>)>(256);
    let cut_seen = {
        let f = f.clone();
        move || f.generation.load(Ordering::SeqCst) != generation
    };
    let reader_cut = cut_seen.clone();
    let reader = tokio::spawn(async move {
        let mut buf = vec![0u8; 16 * 1024];
        loop {
            let read = tokio::time::timeout(Duration::from_millis(100), from.read(&mut buf)).await;
            if reader_cut() {
                break;
            }
            match read {
                Ok(Ok(0)) | Ok(Err(_)) => break,
                Ok(Ok(n)) => {
                    if tx.send((Instant::now(), buf[..n].to_vec())).await.is_err() {
                        break;
                    }
                }
                Err(_) => continue, // idle: look at the cut flag again
            }
        }
    });
    loop {
        let next = tokio::time::timeout(Duration::from_millis(100), rx.recv()).await;
        if cut_seen() {
            break;
        }
        let (arrived, chunk) = match next {
            Ok(Some(x)) => x,
            Ok(None) => break,
            Err(_) => continue,
        };
        let release = arrived + Duration::from_millis(f.latency_ms.load(Ordering::SeqCst));
        tokio::time::sleep_until(release.into()).await;
        let bw = f.bandwidth.load(Ordering::SeqCst);
        if bw > 0 {
            tokio::time::sleep(Duration::from_secs_f64(chunk.len() as f64 / bw as f64)).await;
        }
        if cut_seen() || to.write_all(&chunk).await.is_err() {
            break;
        }
    }
    reader.abort();
    let _ = to.shutdown().await;
}

#[cfg(test)]
mod tests {
    use super::*;

    /// An echo server behind the proxy: latency is added, a cut breaks the connection.
    #[test]
    fn proxy_delays_and_cuts() {
        let rt = tokio::runtime::Builder::new_multi_thread()
            .worker_threads(1)
            .enable_all()
            .build()
            .expect("rt");
        let echo = rt.block_on(TcpListener::bind("127.0.0.1:0")).expect("bind");
        let target = echo.local_addr().expect("addr");
        rt.spawn(async move {
            while let Ok((mut s, _)) = echo.accept().await {
                tokio::spawn(async move {
                    let mut b = [0u8; 64];
                    while let Ok(n) = s.read(&mut b).await {
                        if n == 0 || s.write_all(&b[..n]).await.is_err() {
                            break;
                        }
                    }
                });
            }
        });
        let proxy = Proxy::start(target).expect("proxy");
        proxy.set_latency(100);
        rt.block_on(async {
            let mut c = TcpStream::connect(proxy.addr).await.expect("connect");
            let t0 = Instant::now();
            c.write_all(b"ping").await.expect("write");
            let mut b = [0u8; 4];
            c.read_exact(&mut b).await.expect("read");
            let rtt = t0.elapsed();
            assert!(
                rtt >= Duration::from_millis(200),
                "round trip {rtt:?} should include 2 × 100 ms"
            );
            proxy.cut();
            tokio::time::sleep(Duration::from_millis(300)).await;
            let mut b = [0u8; 4];
            let r = tokio::time::timeout(Duration::from_secs(2), async {
                let _ = c.write_all(b"ping").await;
                c.read(&mut b).await
            })
            .await;
            assert!(
                matches!(r, Ok(Ok(0)) | Ok(Err(_))),
                "a cut link must close: {r:?}"
            );
        });
    }
}
