//! Which planner drives: TerraPN or plain DWA. The critics and the window both depend on it.

/// Which planner: TerraPN (G2, τ-scaled window) or plain DWA (G1, δ = 0, fixed limits).
#[derive(Debug, Clone, Copy, PartialEq, Eq, serde::Serialize, serde::Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum Method {
    Terrapn,
    Dwa,
}

impl std::str::FromStr for Method {
    type Err = String;
    fn from_str(s: &str) -> Result<Self, String> {
        match s {
            "terrapn" => Ok(Self::Terrapn),
            "dwa" => Ok(Self::Dwa),
            other => Err(format!("unknown method `{other}` (terrapn or dwa)")),
        }
    }
}
