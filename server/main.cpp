// polymorphd: parses flags, opens the store, listens, runs the io_context on a few threads.

#include <boost/asio/signal_set.hpp>

#include <iostream>
#include <thread>

#include "pg_conn.h"
#include "sessions.h"

int main(int argc, char** argv) {
  using namespace polymorph::server;
  using polymorph::server::pg::redact_url;
  std::vector<std::string> args(argv + 1, argv + argc);
  for (const auto& a : args)
    if (a == "--help" || a == "-h") {
      std::cout << usage_text();
      return 0;
    }
  ServerConfig cfg;
  try {
    cfg = parse_config(args);
    finish_config(cfg);
  } catch (const UsageError& e) {
    std::cerr << "polymorphd: " << e.message << "\n\n" << usage_text();
    return 2;
  }
  try {
    App app(cfg);
    net::io_context ioc{cfg.io_threads};
    auto address = net::ip::make_address(cfg.bind);
    auto listener = std::make_shared<Listener>(ioc, tcp::endpoint{address, static_cast<unsigned short>(cfg.port)}, app);
    listener->run();
    const std::string host = address.is_v6() ? "[" + cfg.bind + "]" : cfg.bind;
    std::cout << "polymorphd listening on http://" << host << ":" << listener->port() << "/ ("
              << (cfg.database.empty() ? "data in " + cfg.data_dir
                                       : "node " + app.cfg.node_id + ", role " + cfg.role + ", database " + redact_url(cfg.database))
              << ")" << std::endl;

    net::signal_set signals(ioc, SIGINT, SIGTERM);
    signals.async_wait([&](const boost::system::error_code&, int) {
      listener->stop();
      ioc.stop();
    });
    std::vector<std::thread> threads;
    for (int i = 1; i < cfg.io_threads; ++i) threads.emplace_back([&] { ioc.run(); });
    ioc.run();
    for (auto& t : threads) t.join();
    // Workers may still post to the io_context: stop them before it goes away.
    app.shutdown();
    std::cerr << "polymorphd: stopped\n";
  } catch (const polymorph::Error& e) {
    std::cerr << "polymorphd: " << e.what() << '\n';
    return 1;
  } catch (const std::exception& e) {
    std::cerr << "polymorphd: " << e.what() << '\n';
    return 1;
  }
  return 0;
}
