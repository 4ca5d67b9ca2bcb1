//! Attribute numbers and the posts they stand for (thesis §5.1, listing B.1 `Q.Att`).
//!
//! Followers are `1..=M`, leaders `M+1..=M+L`, the virtual leader V is
//! `M+L+1`. Control laws, the topology and the polygon are all tied to
//! attribute numbers; vehicles change attribute at a goal (ch. 6).

use std::fmt;

use serde::{Deserialize, Serialize};
use thiserror::Error;

/// An attribute number, 1-based as in the thesis.
#[derive(Clone, Copy, Debug, PartialEq, Eq, PartialOrd, Ord, Hash, Serialize, Deserialize)]
#[serde(try_from = "u16", into = "u16")]
pub struct Attribute(u16);

impl Attribute {
    /// `None` for 0: attributes count from 1.
    pub const fn new(number: u16) -> Option<Self> {
        if number == 0 {
            None
        } else {
            Some(Self(number))
        }
    }

    pub const fn get(self) -> u16 {
        self.0
    }

    /// 0-based index for tables indexed by attribute.
    pub const fn index(self) -> usize {
        self.0 as usize - 1
    }

    /// Inverse of [`Attribute::index`].
    pub const fn from_index(index: usize) -> Self {
        Self(index as u16 + 1)
    }
}

impl TryFrom<u16> for Attribute {
    type Error = String;
    fn try_from(n: u16) -> Result<Self, Self::Error> {
        Self::new(n).ok_or_else(|| "attribute numbers start at 1".to_owned())
    }
}

impl From<Attribute> for u16 {
    fn from(a: Attribute) -> u16 {
        a.0
    }
}

impl fmt::Display for Attribute {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        write!(f, "#{}", self.0)
    }
}

/// What an attribute number stands for, given the roster: its post in the
/// formation (a vehicle's flying role is [`crate::scenario::VehicleRole`]).
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Post {
    /// No sensor; converges into the leaders' hull (eq. 5.8-5.10).
    Follower,
    /// LiDAR; keeps its polygon vertex (eq. 5.1-5.7).
    Leader(LeaderIndex),
    /// Exogenous reference, no body.
    Virtual,
}

/// 0-based position of a leader in attribute order: attribute `M+1+index`.
#[derive(Clone, Copy, Debug, PartialEq, Eq, PartialOrd, Ord, Hash, Serialize, Deserialize)]
#[serde(transparent)]
pub struct LeaderIndex(pub u16);

impl LeaderIndex {
    /// The front-right leader, attribute M+1.
    pub const FRONT_RIGHT: Self = Self(0);
    /// The front-left leader, attribute M+2.
    pub const FRONT_LEFT: Self = Self(1);

    pub const fn get(self) -> usize {
        self.0 as usize
    }
}

/// Why a roster cannot exist.
#[derive(Debug, Error, PartialEq, Eq)]
pub enum RosterError {
    #[error("{0} leaders: a containment hull needs at least 3")]
    TooFewLeaders(u16),
    #[error("{followers} followers + {leaders} leaders do not fit in 16-bit attribute numbers")]
    TooMany { followers: u16, leaders: u16 },
}

/// How many followers and leaders there are; maps attributes to their posts.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize)]
#[serde(try_from = "RosterCounts", into = "RosterCounts")]
pub struct Roster {
    followers: u16,
    leaders: u16,
}

#[derive(Serialize, Deserialize)]
struct RosterCounts {
    followers: u16,
    leaders: u16,
}

impl TryFrom<RosterCounts> for Roster {
    type Error = RosterError;
    fn try_from(c: RosterCounts) -> Result<Self, RosterError> {
        Roster::new(c.followers, c.leaders)
    }
}

impl From<Roster> for RosterCounts {
    fn from(r: Roster) -> Self {
        Self {
            followers: r.followers,
            leaders: r.leaders,
        }
    }
}

impl Roster {
    pub fn new(followers: u16, leaders: u16) -> Result<Self, RosterError> {
        if leaders < 3 {
            return Err(RosterError::TooFewLeaders(leaders));
        }
        if u32::from(followers) + u32::from(leaders) + 1 > u32::from(u16::MAX) {
            return Err(RosterError::TooMany { followers, leaders });
        }
        Ok(Self { followers, leaders })
    }

    /// M followers, L leaders of the thesis (fig. 5.3).
    pub const THESIS: Self = Self {
        followers: 4,
        leaders: 4,
    };

    pub const fn followers(self) -> usize {
        self.followers as usize
    }

    pub const fn leaders(self) -> usize {
        self.leaders as usize
    }

    /// Vehicles with a body: M + L.
    pub const fn vehicles(self) -> usize {
        self.followers() + self.leaders()
    }

    /// V = M + L + 1.
    pub const fn virtual_leader(self) -> Attribute {
        Attribute(self.followers + self.leaders + 1)
    }

    pub fn leader(self, index: LeaderIndex) -> Attribute {
        debug_assert!(index.get() < self.leaders());
        Attribute(self.followers + 1 + index.0)
    }

    pub fn post(self, a: Attribute) -> Option<Post> {
        let n = a.get();
        if n <= self.followers {
            Some(Post::Follower)
        } else if n <= self.followers + self.leaders {
            Some(Post::Leader(LeaderIndex(n - self.followers - 1)))
        } else if a == self.virtual_leader() {
            Some(Post::Virtual)
        } else {
            None
        }
    }

    pub fn follower_attributes(self) -> impl Iterator<Item = Attribute> {
        (1..=self.followers).map(Attribute)
    }

    pub fn leader_attributes(self) -> impl Iterator<Item = Attribute> {
        (self.followers + 1..=self.followers + self.leaders).map(Attribute)
    }

    /// Every vehicle with a body, 1..=M+L.
    pub fn vehicle_attributes(self) -> impl Iterator<Item = Attribute> {
        (1..=self.followers + self.leaders).map(Attribute)
    }

    /// "F3", "L5", "V", or "#12" for a number outside the roster.
    pub fn label(self, a: Attribute) -> String {
        match self.post(a) {
            Some(Post::Follower) => format!("F{}", a.get()),
            Some(Post::Leader(_)) => format!("L{}", a.get()),
            Some(Post::Virtual) => "V".to_owned(),
            None => a.to_string(),
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn a(n: u16) -> Attribute {
        Attribute::new(n).unwrap()
    }

    #[test]
    fn thesis_roles() {
        let r = Roster::THESIS;
        assert_eq!(r.post(a(4)), Some(Post::Follower));
        assert_eq!(r.post(a(5)), Some(Post::Leader(LeaderIndex::FRONT_RIGHT)));
        assert_eq!(r.post(a(8)), Some(Post::Leader(LeaderIndex(3))));
        assert_eq!(r.post(a(9)), Some(Post::Virtual));
        assert_eq!(r.post(a(10)), None);
        assert_eq!(r.label(a(6)), "L6");
        assert_eq!(r.label(a(12)), "#12");
        assert_eq!(Attribute::new(0), None);
    }

    #[test]
    fn roster_needs_three_leaders() {
        assert_eq!(Roster::new(4, 2), Err(RosterError::TooFewLeaders(2)));
        assert!(Roster::new(0, 3).is_ok());
        assert!(matches!(
            Roster::new(u16::MAX, 3),
            Err(RosterError::TooMany { .. })
        ));
    }
}
