// The plugin_config items and the table of keys the udp and vht plug-ins take them through
// (force_control/plugins/plugin_items.hpp).
#include "plugin_items.hpp"

#include <gtest/gtest.h>

#include <cstdint>
#include <stdexcept>
#include <string>
#include <vector>

namespace hapticd::force::plugins {
namespace {

/// The message take_config_items throws for `config`, or "" when it takes every item.
std::string refusal(const char* config, std::initializer_list<ConfigKey> keys) {
  try {
    take_config_items(config, "demo", keys);
  } catch (const std::runtime_error& e) {
    return e.what();
  }
  return "";
}

TEST(PluginItems, ItemsAreSplitOnSpacesWithKeyAndValue) {
  const auto items = config_items("  a=1  b  c=x=y ");
  ASSERT_EQ(items.size(), 3U);
  EXPECT_EQ(items[0].item, "a=1");
  EXPECT_EQ(items[0].key, "a");
  EXPECT_EQ(items[0].value, "1");
  EXPECT_EQ(items[1].key, "b");
  EXPECT_EQ(items[1].value, "");
  EXPECT_EQ(items[2].key, "c");
  EXPECT_EQ(items[2].value, "x=y");
  EXPECT_TRUE(config_items(nullptr).empty());
}

TEST(PluginItems, EachItemGoesToTheKeyOfItsName) {
  std::uint32_t n = 0;
  std::vector<std::string> names;
  const auto name = [&names](const ConfigItem& i) {
    names.push_back(i.value);
    return true;
  };
  EXPECT_EQ(refusal("name=a periods=7 name=b",
                    {{"name", "NAME", name}, {"periods", "N", whole_number(n, 1, 10)}}),
            "");
  EXPECT_EQ(n, 7U);
  EXPECT_EQ(names, (std::vector<std::string>{"a", "b"}));
  EXPECT_EQ(refusal(nullptr, {{"periods", "N", whole_number(n, 1, 10)}}), "");
}

TEST(PluginItems, AnUnknownKeyGetsTheUsageOfEveryKeyInOrder) {
  std::uint32_t n = 0;
  EXPECT_EQ(refusal("periods=3 colour=red", {{"periods", "N", whole_number(n, 1, 10)},
                                             {"bridge", "HOST:PORT", whole_number(n, 1, 10)}}),
            "plugin_config item 'colour=red': the demo plug-in takes periods=N, bridge=HOST:PORT");
  EXPECT_EQ(n, 3U);  // the items before it were taken
}

TEST(PluginItems, AValueItsKeyDoesNotTakeGetsTheUsage) {
  const auto non_empty = [](const ConfigItem& i) { return !i.value.empty(); };
  EXPECT_EQ(refusal("name=", {{"name", "NAME", non_empty}}),
            "plugin_config item 'name=': the demo plug-in takes name=NAME");
  EXPECT_EQ(refusal("name", {{"name", "NAME", non_empty}}),
            "plugin_config item 'name': the demo plug-in takes name=NAME");
}

TEST(PluginItems, AKeysOwnErrorPassesThrough) {
  std::uint32_t n = 5;
  EXPECT_EQ(refusal("periods=11", {{"periods", "N", whole_number(n, 1, 10)}}),
            "plugin_config item 'periods=11': must be a whole number in 1..10");
  EXPECT_EQ(refusal("periods=0x3", {{"periods", "N", whole_number(n, 1, 10)}}),
            "plugin_config item 'periods=0x3': must be a whole number in 1..10");
  EXPECT_EQ(n, 5U);  // left as it was
}

}  // namespace
}  // namespace hapticd::force::plugins
