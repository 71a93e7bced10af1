//! Opening a humotion service (publish-subscribe and event, with humotion's settings) and
//! inspecting one that exists: what it carries, how it differs, room in shared memory.

use iceoryx2::prelude::*;

use crate::{MAX_PUBLISHERS, MAX_SUBSCRIBERS, SUBSCRIBER_QUEUE, TransportError};

/// The iceoryx2 ports of one service, for either side: a publish-subscribe service of
/// `[S]` slices with user header `H` (history 1, a bounded queue with safe overflow), and an
/// event service of the same name. Trajectories and arm states use it alike.
pub(crate) struct Endpoint<S, H>
where
    S: std::fmt::Debug + ZeroCopySend,
    H: std::fmt::Debug + ZeroCopySend,
{
    pub(crate) name: String,
    /// Held for the ports' lifetime: the node is this process's registration (its removal
    /// is what lets others clean up after a crash).
    _node: Node<ipc::Service>,
    pub(crate) pubsub: iceoryx2::service::port_factory::publish_subscribe::PortFactory<ipc::Service, [S], H>,
    pub(crate) event: iceoryx2::service::port_factory::event::PortFactory<ipc::Service>,
}

impl<S, H> std::fmt::Debug for Endpoint<S, H>
where
    S: std::fmt::Debug + ZeroCopySend,
    H: std::fmt::Debug + ZeroCopySend,
{
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("Endpoint").field("name", &self.name).finish_non_exhaustive()
    }
}

impl<S, H> Endpoint<S, H>
where
    S: std::fmt::Debug + ZeroCopySend,
    H: std::fmt::Debug + ZeroCopySend,
{
    /// Opens or creates `service`; `kind` ("trajectory", "arm-state") names it in errors.
    pub(crate) fn open(service: &str, kind: &str) -> Result<Self, TransportError> {
        // iceoryx2 warns on stderr when it runs on its built-in configuration (as we do);
        // keep its log to errors unless IOX2_LOG_LEVEL says otherwise.
        set_log_level_from_env_or(LogLevel::Error);
        let name: ServiceName =
            service.try_into().map_err(|_| TransportError::InvalidName(service.to_owned()))?;
        let failed = |what: &str, e: &dyn std::fmt::Display| TransportError::Service {
            service: service.to_owned(),
            message: format!("{what}: {e}"),
        };
        let node = NodeBuilder::new().create::<ipc::Service>().map_err(|e| failed("node", &e))?;
        // Processes that died without closing (killed, crashed) leave nodes and ports behind;
        // remove them before they count against the service's limits.
        let _ = node.try_cleanup_dead_nodes();
        let pubsub = node
            .service_builder(&name)
            .publish_subscribe::<[S]>()
            .user_header::<H>()
            .history_size(1)
            .subscriber_max_buffer_size(SUBSCRIBER_QUEUE)
            .subscriber_max_borrowed_samples(2)
            .max_publishers(MAX_PUBLISHERS)
            .max_subscribers(MAX_SUBSCRIBERS)
            .enable_safe_overflow(true)
            .open_or_create()
            .map_err(|e| {
                let found =
                    existing_service::<S, H>(&name).unwrap_or_else(|| "its settings could not be read".into());
                failed(
                    &format!(
                        "cannot open it as a humotion {kind} service ({} header, [{}] samples, at most {MAX_PUBLISHERS} publishers and {MAX_SUBSCRIBERS} subscribers, history 1, queue {SUBSCRIBER_QUEUE}, 2 borrowed samples, safe overflow); {found}",
                        short_type_name::<H>(),
                        short_type_name::<S>()
                    ),
                    &e,
                )
            })?;
        let event = node
            .service_builder(&name)
            .event()
            .max_notifiers(MAX_PUBLISHERS)
            .max_listeners(MAX_SUBSCRIBERS)
            .open_or_create()
            .map_err(|e| failed("event service", &e))?;
        Ok(Self { name: service.to_owned(), _node: node, pubsub, event })
    }

    /// A subscriber and a listener on this service, announced to its publishers (the hello
    /// event, so that a serving publisher hands over its last message).
    #[allow(clippy::type_complexity)]
    pub(crate) fn subscribe(
        &self,
    ) -> Result<
        (
            iceoryx2::port::subscriber::Subscriber<ipc::Service, [S], H>,
            iceoryx2::port::listener::Listener<ipc::Service>,
        ),
        TransportError,
    > {
        let subscriber =
            self.pubsub.subscriber_builder().create().map_err(|e| self.port_error("subscriber", &e))?;
        let listener = self.event.listener_builder().create().map_err(|e| self.port_error("listener", &e))?;
        let hello = self.event.notifier_builder().create().map_err(|e| self.port_error("notifier", &e))?;
        hello
            .notify_with_custom_event_id(EventId::new(crate::HELLO_EVENT))
            .map_err(|e| self.port_error("hello", &e))?;
        Ok((subscriber, listener))
    }

    /// A publisher of slices growing from `initial_len` items, and a notifier.
    #[allow(clippy::type_complexity)]
    pub(crate) fn publish(
        &self,
        initial_len: usize,
    ) -> Result<
        (
            iceoryx2::port::publisher::Publisher<ipc::Service, [S], H>,
            iceoryx2::port::notifier::Notifier<ipc::Service>,
        ),
        TransportError,
    > {
        let publisher = self
            .pubsub
            .publisher_builder()
            .initial_max_slice_len(initial_len)
            .allocation_strategy(AllocationStrategy::PowerOfTwo)
            .create()
            .map_err(|e| self.port_error("publisher", &e))?;
        let notifier = self.event.notifier_builder().create().map_err(|e| self.port_error("notifier", &e))?;
        Ok((publisher, notifier))
    }

    pub(crate) fn port_error(&self, what: &str, e: &dyn std::fmt::Display) -> TransportError {
        TransportError::Port { service: self.name.clone(), message: format!("{what}: {e}") }
    }
}

/// Where iceoryx2 keeps shared-memory segments on Linux.
pub const SHARED_MEMORY_DIR: &str = "/dev/shm";

/// Bytes free for unprivileged use in [`SHARED_MEMORY_DIR`], if it can be told.
pub fn shared_memory_free() -> Option<u64> {
    let path = std::ffi::CString::new(SHARED_MEMORY_DIR).ok()?;
    // SAFETY: statvfs writes into the zeroed struct it is given; the path is NUL-terminated.
    let mut stats: libc::statvfs = unsafe { std::mem::zeroed() };
    if unsafe { libc::statvfs(path.as_ptr(), &mut stats) } != 0 {
        return None;
    }
    Some(stats.f_bavail as u64 * stats.f_frsize as u64)
}

/// What an existing publish-subscribe service `service` carries: its user header's and
/// payload's iceoryx2 type names (`humotion::TrajectoryHeader/v1`, `humotion::WireSample/v1`);
/// `None` when there is no such service (or its name is invalid).
pub fn service_types(service: &str) -> Option<(String, String)> {
    set_log_level_from_env_or(LogLevel::Error);
    let name: ServiceName = service.try_into().ok()?;
    let details =
        ipc::Service::details(&name, Config::global_config(), MessagingPattern::PublishSubscribe).ok()??;
    let types = details.static_details.publish_subscribe().message_type_details();
    Some((types.user_header.type_name().to_string(), types.payload.type_name().to_string()))
}

/// The last segment of a Rust type name: `TrajectoryHeader`, not its module path.
fn short_type_name<T>() -> &'static str {
    let name = std::any::type_name::<T>();
    name.rsplit("::").next().unwrap_or(name)
}

/// What the existing publish-subscribe service `name` carries and admits, and which of its
/// types and settings differ from humotion's (`H` header, `[S]` payload), for the message
/// when it cannot be opened.
fn existing_service<S: ZeroCopySend, H: ZeroCopySend>(name: &ServiceName) -> Option<String> {
    let details =
        ipc::Service::details(name, Config::global_config(), MessagingPattern::PublishSubscribe).ok()??;
    let config = details.static_details.publish_subscribe();
    let types = config.message_type_details();
    let (header, payload) =
        (types.user_header.type_name().to_string(), types.payload.type_name().to_string());
    // SAFETY: `type_name` only returns the name the type was derived with; it is unsafe for
    // implementers (the name must be unique), not for callers.
    let (our_header, our_payload) =
        unsafe { (<H as ZeroCopySend>::type_name(), <S as ZeroCopySend>::type_name()) };
    let mut differ = Vec::new();
    let mut compare = |what: &str, there: String, here: String| {
        if there != here {
            differ.push(format!("{what} {there} (humotion: {here})"));
        }
    };
    compare("user header", format!("`{header}`"), format!("`{our_header}`"));
    compare("payload", format!("`{payload}`"), format!("`{our_payload}`"));
    compare("max publishers", config.max_publishers().to_string(), MAX_PUBLISHERS.to_string());
    compare("max subscribers", config.max_subscribers().to_string(), MAX_SUBSCRIBERS.to_string());
    compare("history", config.history_size().to_string(), "1".into());
    compare(
        "subscriber queue",
        config.subscriber_max_buffer_size().to_string(),
        SUBSCRIBER_QUEUE.to_string(),
    );
    compare("borrowed samples", config.subscriber_max_borrowed_samples().to_string(), "2".into());
    compare("safe overflow", config.has_safe_overflow().to_string(), "true".into());
    Some(if differ.is_empty() {
        format!("it exists with user header `{header}`, payload `{payload}` and humotion's settings")
    } else {
        format!("it exists, and differs in {}", differ.join(", "))
    })
}
