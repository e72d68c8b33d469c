//! The network's parameters as [`NamedTensor`]s (module path, shape, little-endian f32), so weights are
//! a plain part of the wire contract rather than a burn-version-specific file format.
//!
//! Every float parameter, BatchNorm running statistics included, is named `net.<module path>`.
//! Importing is strict: a missing, unused, misshapen or non-finite tensor is an error naming it.

use super::net::CostNet;
use burn::module::{ModuleMapper, ModuleVisitor, Param};
use burn::prelude::*;
use std::collections::HashMap;
use terrapn_protocol::NamedTensor;

/// Prefix of the network's tensors in [`terrapn_protocol::WeightsBody::tensors`].
pub const NET_PREFIX: &str = "net.";

#[derive(Debug, thiserror::Error)]
pub enum TensorError {
    #[error("weights lack tensor(s) {0:?}")]
    Missing(Vec<String>),
    #[error("weights hold tensor(s) this architecture does not have: {0:?}")]
    Unused(Vec<String>),
    #[error("{0}")]
    Invalid(String),
}

struct Exporter {
    path: Vec<String>,
    out: Vec<NamedTensor>,
    errors: Vec<String>,
}

impl ModuleVisitor for Exporter {
    fn enter_module(&mut self, name: &str, _container_type: &str) {
        self.path.push(name.to_string());
    }
    fn exit_module(&mut self, _name: &str, _container_type: &str) {
        self.path.pop();
    }
    fn visit_float<const D: usize>(&mut self, param: &Param<Tensor<D>>) {
        let name = format!("{NET_PREFIX}{}", self.path.join("."));
        let tensor = param.transform_for_save().val();
        let shape: Vec<u32> = tensor.dims().iter().map(|&d| d as u32).collect();
        match tensor.into_data().convert::<f32>().try_to_vec::<f32>() {
            Ok(values) => self.out.push(NamedTensor::from_values(&name, &shape, &values)),
            Err(e) => self.errors.push(format!("{name}: {e:?}")),
        }
    }
}

/// The network's parameters, in module order.
pub fn export(net: &CostNet) -> Result<Vec<NamedTensor>, TensorError> {
    let mut exporter = Exporter {
        path: Vec::new(),
        out: Vec::new(),
        errors: Vec::new(),
    };
    net.visit(&mut exporter);
    if exporter.errors.is_empty() {
        Ok(exporter.out)
    } else {
        Err(TensorError::Invalid(exporter.errors.join("; ")))
    }
}

struct Importer<'a> {
    path: Vec<String>,
    tensors: HashMap<&'a str, &'a NamedTensor>,
    device: Device,
    missing: Vec<String>,
    errors: Vec<String>,
}

impl Importer<'_> {
    fn take(&mut self, expected: &[usize]) -> Option<TensorData> {
        let name = format!("{NET_PREFIX}{}", self.path.join("."));
        let Some(t) = self.tensors.remove(name.as_str()) else {
            self.missing.push(name);
            return None;
        };
        let shape: Vec<usize> = t.shape.iter().map(|&d| d as usize).collect();
        if shape != expected {
            self.errors.push(format!(
                "{name}: shape {shape:?}, the architecture needs {expected:?}"
            ));
            return None;
        }
        match t.values() {
            Ok(v) if v.iter().all(|x| x.is_finite()) => Some(TensorData::new(v, shape)),
            Ok(_) => {
                self.errors.push(format!("{name}: non-finite value"));
                None
            }
            Err(e) => {
                self.errors.push(e);
                None
            }
        }
    }
}

impl ModuleMapper for Importer<'_> {
    fn enter_module(&mut self, name: &str, _container_type: &str) {
        self.path.push(name.to_string());
    }
    fn exit_module(&mut self, _name: &str, _container_type: &str) {
        self.path.pop();
    }
    fn map_float<const D: usize>(&mut self, param: Param<Tensor<D>>) -> Param<Tensor<D>> {
        let expected = param.lazy_shape().to_vec();
        match self.take(&expected) {
            Some(data) => {
                let id = param.id;
                param.transform_for_load(Tensor::from_data(data, &self.device), id)
            }
            None => param,
        }
    }
}

/// Load `tensors` (those named `net.*`; others are ignored) into `net`.
pub fn import(net: CostNet, tensors: &[NamedTensor], device: &Device) -> Result<CostNet, TensorError> {
    let mut importer = Importer {
        path: Vec::new(),
        tensors: tensors
            .iter()
            .filter(|t| t.name.starts_with(NET_PREFIX))
            .map(|t| (t.name.as_str(), t))
            .collect(),
        device: device.clone(),
        missing: Vec::new(),
        errors: Vec::new(),
    };
    let net = net.map(&mut importer);
    if !importer.errors.is_empty() {
        return Err(TensorError::Invalid(importer.errors.join("; ")));
    }
    if !importer.missing.is_empty() {
        return Err(TensorError::Missing(importer.missing));
    }
    if !importer.tensors.is_empty() {
        let mut unused: Vec<String> = importer.tensors.keys().map(|k| k.to_string()).collect();
        unused.sort();
        return Err(TensorError::Unused(unused));
    }
    Ok(net)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn every_parameter_is_exported_under_its_module_path() {
        let dev = Device::flex();
        let net = CostNet::new(&dev);
        let params = net.num_params();
        let tensors = export(&net).expect("export");
        let values: usize = tensors.iter().map(|t| t.data.len() / 4).sum();
        assert!(values >= params, "{values} values for {params} params");
        assert!(tensors.iter().any(|t| t.name == "net.stem.c.weight"));
        // BatchNorm running statistics travel too: a model without them predicts differently.
        let names: Vec<&str> = tensors.iter().map(|t| t.name.as_str()).collect();
        assert!(names.iter().any(|n| n.contains("running")), "{names:?}");
    }

    #[test]
    fn a_missing_misshapen_or_nan_tensor_is_an_error_naming_it() {
        let dev = Device::flex();
        let good = export(&CostNet::new(&dev)).expect("export");
        let missing: Vec<NamedTensor> = good[1..].to_vec();
        let err = import(CostNet::new(&dev), &missing, &dev).expect_err("missing");
        assert!(err.to_string().contains(&good[0].name), "{err}");

        let mut bad_shape = good.clone();
        bad_shape[0].shape.push(1);
        assert!(import(CostNet::new(&dev), &bad_shape, &dev).is_err());

        let mut nan = good.clone();
        nan[0].data[..4].copy_from_slice(&f32::NAN.to_le_bytes());
        let err = import(CostNet::new(&dev), &nan, &dev).expect_err("nan");
        assert!(err.to_string().contains("non-finite"), "{err}");

        let mut extra = good;
        extra.push(NamedTensor::from_values("net.extra", &[1], &[0.0]));
        assert!(matches!(
            import(CostNet::new(&dev), &extra, &dev),
            Err(TensorError::Unused(_))
        ));
    }
}
