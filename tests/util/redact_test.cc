// URL credentials: what navi-gen logs, puts in errors and stores of its --endpoint.
#include <gtest/gtest.h>

#include "util/redact.h"

namespace navidrive {
namespace {

TEST(Redact, UserinfoAndCredentialParametersAreHidden) {
  EXPECT_EQ(RedactUrl("http://u:sk-SECRET@host/v1"), "http://[redacted]@host/v1");
  EXPECT_EQ(RedactUrl("https://sk-ONLYUSER@host:8000/v1/chat/completions"), "https://[redacted]@host:8000/v1/chat/completions");
  EXPECT_EQ(RedactUrl("http://u:p@ss@host/v1"), "http://[redacted]@host/v1");  // an '@' in the password
  EXPECT_EQ(RedactUrl("http://host/v1?key=abcd1234&model=m&token=t0k3n#frag"),
            "http://host/v1?key=[redacted]&model=m&token=[redacted]#frag");
  EXPECT_EQ(RedactUrl("http://host/v1?API_KEY=zz99&Access_Token=yy88"),
            "http://host/v1?API_KEY=[redacted]&Access_Token=[redacted]");
  // Nothing to hide: as given (an '@' in the path is no userinfo).
  for (const char* plain : {"http://localhost:8000/v1", "http://host/v1/a@b?model=key", "not a url", "--k=6", ""}) {
    EXPECT_EQ(RedactUrl(plain), plain);
  }
}

TEST(Redact, SecretsAreRemovedFromOtherText) {
  const auto secrets = UrlSecrets("http://u:sk-SECRET@host/v1?token=t0k3n&key=ab");
  ASSERT_EQ(secrets, (std::vector<std::string>{"sk-SECRET", "t0k3n"}));  // "ab": too short to search for
  std::string reply = "echo: Authorization sk-SECRET, url ?token=t0k3n, again sk-SECRET";
  RedactSecrets(secrets, &reply);
  EXPECT_EQ(reply, "echo: Authorization [redacted], url ?token=[redacted], again [redacted]");
}

}  // namespace
}  // namespace navidrive
