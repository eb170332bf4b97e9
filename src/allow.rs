//! Who may talk to rigmap over the network: lists of hosts and networks (`"192.168.1.20"`,
//! `"192.168.1.0/24"`, `"::1"`, `"fd00::/8"`), for `[source] allow` (whose skeleton frames
//! drive the puppet) and `[service] allow` (who may send control messages). A UDP source
//! address can be forged by anyone on the LAN, so an allow list keeps strangers out but proves
//! nothing: releasing an e-stop also needs the shared secret (see `service::control`).

use std::net::IpAddr;

use ipnet::IpNet;

/// A list of networks; a host is a network of one address.
#[derive(Debug, Clone, PartialEq, Eq, Default)]
pub struct Allow {
    nets: Vec<IpNet>,
}

/// An allow-list entry that is neither a host nor a network.
#[derive(Debug, Clone, PartialEq, Eq, thiserror::Error)]
#[error("{0:?} is neither a host nor a network")]
pub struct NotAnAddress(pub String);

impl Allow {
    /// The loopback addresses, IPv4 and IPv6.
    pub fn loopback() -> Allow {
        Allow {
            nets: vec![
                "127.0.0.0/8".parse().expect("a network"),
                "::1/128".parse().expect("a network"),
            ],
        }
    }

    /// Parses each entry as a network (`a.b.c.d/n`) or a host (`a.b.c.d`); the entry that is
    /// neither is the error.
    pub fn parse<S: AsRef<str>>(entries: &[S]) -> Result<Allow, NotAnAddress> {
        let nets = entries
            .iter()
            .map(|e| {
                let e = e.as_ref().trim();
                e.parse::<IpNet>()
                    .or_else(|_| e.parse::<IpAddr>().map(IpNet::from))
                    .map_err(|_| NotAnAddress(e.to_string()))
            })
            .collect::<Result<_, _>>()?;
        Ok(Allow { nets })
    }

    /// Both lists.
    pub fn and(mut self, other: &Allow) -> Allow {
        for n in &other.nets {
            if !self.nets.contains(n) {
                self.nets.push(*n);
            }
        }
        self
    }

    /// Whether `ip` is in one of the networks (an IPv4 address arriving on an IPv6 socket as
    /// `::ffff:a.b.c.d` counts as itself).
    pub fn contains(&self, ip: IpAddr) -> bool {
        let ip = match ip {
            IpAddr::V6(v6) => v6.to_ipv4_mapped().map_or(ip, IpAddr::V4),
            v4 => v4,
        };
        self.nets.iter().any(|n| n.contains(&ip))
    }

    pub fn is_empty(&self) -> bool {
        self.nets.is_empty()
    }

    /// Only loopback addresses: nothing from another host gets in.
    pub fn only_loopback(&self) -> bool {
        self.nets.iter().all(|n| n.addr().is_loopback())
    }
}

impl std::fmt::Display for Allow {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        for (k, n) in self.nets.iter().enumerate() {
            if k > 0 {
                f.write_str(", ")?;
            }
            // Hosts as hosts.
            if n.prefix_len() == n.max_prefix_len() {
                write!(f, "{}", n.addr())?;
            } else {
                write!(f, "{n}")?;
            }
        }
        Ok(())
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn hosts_and_networks() {
        let a = Allow::parse(&["192.168.1.0/24", "10.0.0.5", "fd00::/8"]).unwrap();
        assert!(a.contains("192.168.1.77".parse().unwrap()));
        assert!(!a.contains("192.168.2.1".parse().unwrap()));
        assert!(a.contains("10.0.0.5".parse().unwrap()));
        assert!(!a.contains("10.0.0.6".parse().unwrap()));
        assert!(a.contains("fd12::1".parse().unwrap()));
        assert!(
            a.contains("::ffff:192.168.1.3".parse().unwrap()),
            "IPv4-mapped"
        );
        assert_eq!(a.to_string(), "192.168.1.0/24, 10.0.0.5, fd00::/8");
        assert_eq!(
            Allow::parse(&["10.0.0.300"]),
            Err(NotAnAddress("10.0.0.300".into()))
        );
        assert_eq!(
            Allow::parse(&["10.0.0.0/40"]),
            Err(NotAnAddress("10.0.0.0/40".into()))
        );
        let l = Allow::loopback();
        assert!(l.contains("127.0.0.1".parse().unwrap()) && l.contains("::1".parse().unwrap()));
        assert!(!l.contains("192.168.1.1".parse().unwrap()));
        assert!(l.only_loopback() && !a.and(&l).only_loopback());
    }
}
