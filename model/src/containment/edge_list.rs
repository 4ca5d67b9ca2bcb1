//! `[containment] edges`: written out edge by edge, or `"auto"` (also when
//! left out), which the scenario loader derives from the polygon, the
//! follower count and the narrowest gap ([`super::derive`]).

use std::fmt;

use serde::de::{self, SeqAccess, Visitor};
use serde::{Deserialize, Deserializer, Serialize, Serializer};
use toml::Spanned;

use super::spec::EdgeSpec;

/// The interaction topology as the file gives it.
#[derive(Clone, Debug, Default, PartialEq)]
pub enum EdgeList {
    /// `edges = "auto"` or no `edges`: derived when the scenario is loaded.
    #[default]
    Auto,
    /// The edges, each with where it is written (for error lines).
    Listed(Vec<Spanned<EdgeSpec>>),
}

impl EdgeList {
    /// The listed edges; none while still `Auto`.
    pub fn listed(&self) -> &[Spanned<EdgeSpec>] {
        match self {
            Self::Auto => &[],
            Self::Listed(edges) => edges,
        }
    }
}

impl Serialize for EdgeList {
    fn serialize<S: Serializer>(&self, s: S) -> Result<S::Ok, S::Error> {
        match self {
            Self::Auto => s.serialize_str("auto"),
            Self::Listed(edges) => edges.serialize(s),
        }
    }
}

/// Reads `"auto"` or an array of edge tables. Written by hand rather than
/// as an untagged enum: serde's untagged enums buffer the value and lose
/// the spans `Spanned` needs.
struct EdgeListVisitor;

impl<'de> Visitor<'de> for EdgeListVisitor {
    type Value = EdgeList;

    fn expecting(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.write_str("\"auto\" or an array of { to, from, weight } edges")
    }

    fn visit_str<E: de::Error>(self, v: &str) -> Result<EdgeList, E> {
        if v == "auto" {
            Ok(EdgeList::Auto)
        } else {
            Err(E::invalid_value(de::Unexpected::Str(v), &self))
        }
    }

    fn visit_seq<A: SeqAccess<'de>>(self, mut seq: A) -> Result<EdgeList, A::Error> {
        let mut edges = Vec::new();
        while let Some(e) = seq.next_element::<Spanned<EdgeSpec>>()? {
            edges.push(e);
        }
        Ok(EdgeList::Listed(edges))
    }
}

impl<'de> Deserialize<'de> for EdgeList {
    fn deserialize<D: Deserializer<'de>>(d: D) -> Result<Self, D::Error> {
        d.deserialize_any(EdgeListVisitor)
    }
}
